"""mlrt-design: model, design and validate the LPIDDC controller of a magnetically
levitated rotary table (Xu, Zhang, Xu, Sensors 22 (2022) 4270).

Data flows one way: config → magnetics → dynamics → design → sim; plotting, the
report and the CLI sit on top. Subpackages are imported on demand.
"""

from mlrt_design.config import Config, load_config
from mlrt_design.errors import ConfigError, MlrtInputError, SimulationDiverged

__version__ = "0.1.0"

__all__ = [
    "Config",
    "load_config",
    "ConfigError",
    "MlrtInputError",
    "SimulationDiverged",
    "__version__",
]
