"""Output files checked before a command does its work, so a typo costs a second, not a run.

(Output folders: `mlrt_design._atomic.check_output_dir`, which the writers use too.)"""

from __future__ import annotations

import os
from pathlib import Path

from mlrt_design.errors import MlrtInputError

__all__ = ["require_output_file"]


def require_output_file(path: str | Path, name: str, suffix: str) -> Path:
    """`path` as a file with `suffix` in an existing, writable folder; else MlrtInputError naming `name`."""
    path = Path(path)
    if path.suffix.lower() != suffix:
        raise MlrtInputError(f"`{name}` must name a {suffix} file; got {str(path)!r}")
    if path.is_dir():
        raise MlrtInputError(f"`{name}` must be a file; got {str(path)!r}, which is a directory")
    folder = path.absolute().parent
    if not folder.is_dir():
        raise MlrtInputError(f"`{name}` must be in an existing folder; got {str(path)!r}")
    if not os.access(folder, os.W_OK | os.X_OK) or (path.exists() and not os.access(path, os.W_OK)):
        raise MlrtInputError(f"`{name}` must be a writable file; got {str(path)!r}")
    return path
