"""Export the designed controller as C99, generated from the CasADi graph the simulation runs.

- `export_controller(config, out, precision)`: the six-axis controller's sources, header, glue,
  example and Makefile in a folder (`api`);
- `controller.exported_controller` / `controller_from_step`: the Functions generated (the loop's
  own controller part, `sim.loop.controller_function`), `learning.learning_update_function`: the
  trial-boundary update of the learning law (Eq. 18);
- `inloop.run_plan_exported`: a run plan with its controller replaced by the compiled C (ctypes).
"""

from mlrt_design.export.api import export_controller
from mlrt_design.export.errors import ExportUnsupported

__all__ = ["export_controller", "ExportUnsupported"]
