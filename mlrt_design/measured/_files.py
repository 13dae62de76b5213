"""Reading measurement files: size limit, leading comment lines, and the error that names file, row, column."""

from __future__ import annotations

import io
from pathlib import Path

from mlrt_design._validate import shown
from mlrt_design.errors import MlrtInputError

__all__ = ["MeasuredDataError", "MAX_MEASURED_BYTES", "read_table", "cell_error"]

#: largest measurement file read [bytes]: 64 MiB holds a 24 s run at 1 kHz hundreds of times
#: over, and keeps a mistaken multi-GB file from filling the memory of a small machine
MAX_MEASURED_BYTES = 64 * 2**20


class MeasuredDataError(MlrtInputError):
    """A measurement file (indices or trial log) is missing, too large or holds a bad value."""


def cell_error(source: str, row: int | str | None, column: str, what: str, value) -> MeasuredDataError:
    """The one-line error of a bad cell: "<file>: row <r>, column `<col>` must be <what>; got <value>".

    row: 1-based data row (the header and comment lines not counted); None for a fault of the
    column as a whole (missing: named "header row"; too few samples: "all rows").
    """
    where = f"{source}: " + (f"row {row}, " if isinstance(row, int) else f"{row or 'header row'}, ")
    return MeasuredDataError(f"{where}column `{column}` must be {what}; got {shown(value)}")


def _check_size(path: Path, size: int) -> None:
    if size > MAX_MEASURED_BYTES:
        raise MeasuredDataError(
            f"`{path}` must be at most {MAX_MEASURED_BYTES // 2**20} MiB "
            f"(mlrt_design.measured.MAX_MEASURED_BYTES); got {size / 2**20:.1f} MiB"
        )


def read_table(path, *, text_columns: tuple[str, ...] = ()):
    """(DataFrame, comment lines) of a CSV (leading lines starting with "#" are comments) or a
    Parquet file (suffix ".parquet" or ".pq"). `text_columns` are read as strings.

    Raises `MeasuredDataError` for a missing, oversized or unreadable file.
    """
    import pandas as pd

    path = Path(path)
    if not path.is_file():
        raise MeasuredDataError(f"`{path}` must be an existing file; got no such file")
    _check_size(path, path.stat().st_size)
    if path.suffix.lower() in (".parquet", ".pq"):
        try:
            frame = pd.read_parquet(path)
        except Exception as exc:  # pyarrow raises several unrelated types for a broken file
            raise MeasuredDataError(f"`{path}` must be a readable Parquet file; got {exc}") from exc
        return frame, []
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise MeasuredDataError(f"`{path}` must be UTF-8 text (CSV); got {exc}") from exc
    lines = text.splitlines(keepends=True)
    n_comment = 0
    while n_comment < len(lines) and lines[n_comment].lstrip().startswith("#"):
        n_comment += 1
    comments = [line.strip().lstrip("#").strip() for line in lines[:n_comment]]
    body = "".join(lines[n_comment:])
    if not body.strip():
        raise MeasuredDataError(f"`{path}` must hold a header line and data rows; got an empty table")
    try:
        frame = pd.read_csv(
            io.StringIO(body),
            dtype={c: str for c in text_columns},
            keep_default_na=False,
            na_values=[""],
            skipinitialspace=True,
        )
    except (pd.errors.ParserError, ValueError) as exc:
        raise MeasuredDataError(f"`{path}` must be a CSV table; got {exc}".replace("\n", " ")) from exc
    frame.columns = [str(c).strip() for c in frame.columns]
    return frame, comments
