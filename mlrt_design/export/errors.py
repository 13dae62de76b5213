"""The exporter's error: a valid configuration it cannot express in generated C."""

from __future__ import annotations

from mlrt_design.errors import MlrtInputError

__all__ = ["ExportUnsupported"]


class ExportUnsupported(MlrtInputError):
    """The configuration is valid but the exporter cannot generate it; the message names what."""
