"""Write a set of report files all or nothing.

Everything is first written into a fresh temporary folder inside the output folder
(same file system, so the final moves are `os.replace`, atomic per file); only when
every file has been written are they moved into place. A failure before that leaves
the output folder as it was; only the report's own file names are ever replaced.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

from mlrt_design.errors import MlrtInputError


def check_output_dir(out_dir: str | Path) -> Path:
    """Make sure `out_dir` is (or can be made) a writable directory, before any long work."""
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise MlrtInputError(f"`--out` must be a directory; got {str(out)!r}, which is a file")
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=out):
            pass
    except OSError as exc:
        raise MlrtInputError(
            f"`--out` must be a writable directory; got {str(out)!r} ({exc.strerror})"
        ) from None
    return out


def write_files_atomically(out_dir: str | Path, files: dict[str, bytes]) -> list[Path]:
    """Write `files` (relative path → content) under `out_dir`; returns the final paths."""
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise MlrtInputError(f"`--out` must be a directory; got {str(out)!r}, which is a file")
    try:
        out.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(prefix=".report-tmp-", dir=out))
    except OSError as exc:
        raise MlrtInputError(
            f"`--out` must be a writable directory; got {str(out)!r} ({exc.strerror})"
        ) from None
    try:
        for rel, content in files.items():
            path = staging / rel
            path.parent.mkdir(parents=True, exist_ok=True)
            with open(path, "wb") as handle:
                handle.write(content)
                handle.flush()
                os.fsync(handle.fileno())
        final = []
        for rel in files:
            target = out / rel
            target.parent.mkdir(parents=True, exist_ok=True)
            os.replace(staging / rel, target)
            final.append(target)
        return final
    finally:
        shutil.rmtree(staging, ignore_errors=True)
