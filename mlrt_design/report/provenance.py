"""What a report was made with: toolkit and dependency versions, configuration hash."""

from __future__ import annotations

import platform
from importlib import metadata

from mlrt_design.config import Config

#: Distributions whose versions a report records.
TRACKED_DISTRIBUTIONS = (
    "mlrt-design",
    "casadi",
    "control",
    "numpy",
    "scipy",
    "cvxpy",
    "matplotlib",
    "magpylib",
    "tomli-w",
)


def versions() -> dict[str, str]:
    """Installed version of Python and of every tracked distribution."""
    found = {"python": platform.python_version()}
    for name in TRACKED_DISTRIBUTIONS:
        try:
            found[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            found[name] = "not installed"
    return found


def provenance(config: Config) -> dict[str, object]:
    """Versions plus the SHA-256 of the configuration, for `results.json` and the report."""
    return {"config_sha256": config.digest(), "versions": versions()}
