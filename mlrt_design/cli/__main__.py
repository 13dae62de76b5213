import sys

from mlrt_design.cli import main

sys.exit(main())
