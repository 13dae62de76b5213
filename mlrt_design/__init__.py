"""mlrt-design: model, design and validate the LPIDDC controller of a magnetically
levitated rotary table (Xu, Zhang, Xu, Sensors 22 (2022) 4270).

Data flows one way: config → magnetics → dynamics → design → sim → studies, measured data,
calibration → report → CLI; plotting is a leaf anyone may call. The verbs a user starts with
are here, each a thin name for the subpackage function that does the work:

>>> import mlrt_design as mlrt
>>> config = mlrt.Config()                      # or mlrt.load_config("my.toml")
>>> mlrt.check(config)                          # the design gate (design.run_checks)
>>> mlrt.tune(config).config                    # observer and learning-law synthesis (design.tune)
>>> mlrt.simulate(config, "M4", "track1-complex")   # one run on the simulated table (sim.simulate)
>>> mlrt.run_paper(config)                      # the publication's 32 runs (sim.run_paper)
>>> mlrt.calibrate(config, measured)            # the simulated table fitted to measurements
>>> mlrt.write_report(config, "reports")        # the stability report (report.write_report)
>>> mlrt.write_report(config, "reports", mlrt.ReportOptions(tuned=True))   # with optional sections

Subpackages, and the verbs above, are imported on first use, so ``import mlrt_design`` stays cheap.
"""

from importlib import import_module

from mlrt_design.config import Config, load_config
from mlrt_design.errors import ConfigError, MlrtInputError, SimulationDiverged

__version__ = "0.1.0"

#: verb (and the report's options) -> (module, name): resolved on first access (PEP 562), so
#: the gate's start-up pays only for what it uses
_VERBS: dict[str, tuple[str, str]] = {
    "check": ("mlrt_design.design.checks", "run_checks"),
    "tune": ("mlrt_design.design.tuning", "tune"),
    "simulate": ("mlrt_design.sim", "simulate"),
    "run_paper": ("mlrt_design.sim", "run_paper"),
    "calibrate": ("mlrt_design.calibration", "calibrate"),
    "write_report": ("mlrt_design.report", "write_report"),
    "ReportOptions": ("mlrt_design.report", "ReportOptions"),
}

__all__ = [
    "Config",
    "load_config",
    *_VERBS,
    "ConfigError",
    "MlrtInputError",
    "SimulationDiverged",
    "__version__",
]


def __getattr__(name: str):
    try:
        module, attribute = _VERBS[name]
    except KeyError:
        raise AttributeError(f"module 'mlrt_design' has no attribute {name!r}") from None
    value = getattr(import_module(module), attribute)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_VERBS))
