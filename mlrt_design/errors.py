"""Exceptions of mlrt-design.

Every error that bad input can cause subclasses `MlrtInputError` (a `ValueError`),
so callers can catch them and the CLI can turn them into one line and exit code 2.
"""

from __future__ import annotations


class MlrtInputError(ValueError):
    """Bad input: a parameter, file or option outside what is allowed."""


class ConfigError(MlrtInputError):
    """A configuration value, key or file is invalid."""


class SimulationDiverged(RuntimeError):
    """A time-domain run left its bounded region (unstable loop)."""

    def __init__(self, message: str, *, time: float):
        super().__init__(message)
        self.time = time
