"""Files written all or nothing: a temporary file in the target's folder, fsync, `os.replace`.

The one writer of every output and cache file: study chunks and summaries, the tuned and the
calibrated configuration, figures, the compiled CasADi code and the cached tables
(`write_atomically` and `write_bytes_atomically` for content written to a file handle,
`write_path_atomically` for a tool that writes to a path of its own, such as a C compiler), and
a set of files moved into place together (`write_files_atomically`: the report, the paper
suite). A reader never sees half a file, and a failure leaves the target as it was.

Temporary files are created with the permissions of an ordinary new file (0o666 less the
umask), so the result is readable as any file the user writes, and carry `TMP_PREFIX`. Nothing
here imports the rest of the package but its errors, so any layer can use it.
"""

from __future__ import annotations

import os
import secrets
import shutil
import tempfile
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import BinaryIO

from mlrt_design.errors import MlrtInputError

__all__ = [
    "TMP_PREFIX",
    "check_output_dir",
    "write_atomically",
    "write_bytes_atomically",
    "write_files_atomically",
    "write_path_atomically",
]

#: prefix of the temporary files (a reader skips them; a resumed study removes leftovers)
TMP_PREFIX = ".tmp-"
#: prefix of the staging folder of `write_files_atomically`
STAGING_PREFIX = ".report-tmp-"
_FLAGS = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0)


def _fsync_dir(path: Path) -> None:
    # makes the rename itself durable; not available (nor needed) on Windows
    if os.name == "posix":
        fd = os.open(path, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _temporary_name(path: Path) -> Path:
    """A fresh name beside `path`: TMP_PREFIX, the target's name, a random tail (not created)."""
    return path.parent / f"{TMP_PREFIX}{path.name}-{secrets.token_hex(6)}"


def _create(path: Path, write: Callable[[BinaryIO], object]) -> None:
    """Create `path` (it must not exist), call `write(handle)` on it, flush and fsync."""
    fd = os.open(path, _FLAGS, 0o666)
    with os.fdopen(fd, "wb") as handle:
        write(handle)
        handle.flush()
        os.fsync(handle.fileno())


def _moved_into_place(tmp: Path, path: Path, fill: Callable[[Path], None]) -> Path:
    try:
        fill(tmp)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    _fsync_dir(path.parent)
    return path


def write_atomically(path: str | Path, write: Callable[[BinaryIO], object]) -> Path:
    """Call `write(handle)` on a temporary binary file beside `path`, then move it onto `path`.

    On any error (or interruption) the temporary file is removed and `path` is untouched.
    """
    path = Path(path)
    return _moved_into_place(_temporary_name(path), path, lambda tmp: _create(tmp, write))


def write_bytes_atomically(path: str | Path, data: bytes) -> Path:
    """Write `data` to `path` all or nothing (`write_atomically`)."""
    return write_atomically(path, lambda handle: handle.write(data))


def write_path_atomically(path: str | Path, write: Callable[[Path], object]) -> Path:
    """Call `write(tmp)`, which creates the file at the temporary path `tmp` beside `path` (a
    compiler's ``-o``), then fsync it and move it onto `path`; all or nothing as `write_atomically`."""
    path = Path(path)

    def fill(tmp: Path) -> None:
        write(tmp)
        fd = os.open(tmp, os.O_RDONLY | getattr(os, "O_BINARY", 0))
        try:
            os.fsync(fd)
        finally:
            os.close(fd)

    return _moved_into_place(_temporary_name(path), path, fill)


def check_output_dir(out_dir: str | Path, name: str = "--out") -> Path:
    """Make sure `out_dir` is (or can be made) a writable directory, before any long work.

    Raises `MlrtInputError` naming the option `name` otherwise.
    """
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise MlrtInputError(f"`{name}` must be a directory; got {str(out)!r}, which is a file")
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=out):
            pass
    except OSError as exc:
        raise MlrtInputError(
            f"`{name}` must be a writable directory; got {str(out)!r} ({exc.strerror})"
        ) from None
    return out


def write_files_atomically(
    out_dir: str | Path, files: Mapping[str, bytes], name: str = "--out"
) -> list[Path]:
    """Write `files` (relative path → content) under `out_dir` all or nothing; the final paths.

    Every file is first written into a fresh staging folder inside `out_dir` (same file system,
    so the final moves are `os.replace`, atomic per file); only when every file has been written
    are they moved into place. A failure before that leaves `out_dir` as it was; only the
    files named in `files` are ever replaced. `MlrtInputError` naming `name` when `out_dir` is
    not a writable directory.
    """
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise MlrtInputError(f"`{name}` must be a directory; got {str(out)!r}, which is a file")
    try:
        out.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(prefix=STAGING_PREFIX, dir=out))
    except OSError as exc:
        raise MlrtInputError(
            f"`{name}` must be a writable directory; got {str(out)!r} ({exc.strerror})"
        ) from None
    try:
        for rel, content in files.items():
            path = staging / rel
            path.parent.mkdir(parents=True, exist_ok=True)
            _create(path, lambda handle, content=content: handle.write(content))
        final = []
        for rel in files:
            target = out / rel
            target.parent.mkdir(parents=True, exist_ok=True)
            os.replace(staging / rel, target)
            final.append(target)
        for folder in dict.fromkeys(p.parent for p in final):
            _fsync_dir(folder)
        return final
    finally:
        shutil.rmtree(staging, ignore_errors=True)
