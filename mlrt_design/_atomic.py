"""Files written all or nothing: a temporary file in the target's folder, fsync, `os.replace`.

One writer for every single-file output (study chunks and summaries, the tuned configuration);
a report's set of files is staged and moved by `mlrt_design.report.atomic`.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import BinaryIO

__all__ = ["TMP_PREFIX", "write_atomically", "write_bytes_atomically"]

#: prefix of the temporary files (a reader skips them; a resumed study removes leftovers)
TMP_PREFIX = ".tmp-"


def _fsync_dir(path: Path) -> None:
    # makes the rename itself durable; not available (nor needed) on Windows
    if os.name == "posix":
        fd = os.open(path, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def write_atomically(path: str | Path, write: Callable[[BinaryIO], object]) -> Path:
    """Call `write(handle)` on a temporary binary file beside `path`, then move it onto `path`.

    On any error (or interruption) the temporary file is removed and `path` is untouched.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=TMP_PREFIX + path.name + "-", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as handle:
            write(handle)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    _fsync_dir(path.parent)
    return path


def write_bytes_atomically(path: str | Path, data: bytes) -> Path:
    """Write `data` to `path` all or nothing (`write_atomically`)."""
    return write_atomically(path, lambda handle: handle.write(data))
