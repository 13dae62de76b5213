"""The output folder of a study: its manifest, one Parquet file per finished chunk, its summary.

Layout of ``DIR``::

    study.json                 the study's definition and digest (`Study.manifest`)
    rows/chunk-000000.parquet  the rows of chunk 0 (samples 0 … chunk_size − 1), and so on
    summary.json               written by the summary layer once the study is complete

Every file appears whole or not at all: it is written to a temporary name in the same folder,
flushed to disk and moved into place with `os.replace` (atomic on POSIX and Windows). So an
interrupted study leaves only finished chunks (and perhaps a stray temporary, removed when the
study is resumed), and a reader never sees a partial file. One run at a time per folder.
"""

from __future__ import annotations

import json
import re
import tempfile
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from mlrt_design._atomic import TMP_PREFIX, write_atomically, write_bytes_atomically
from mlrt_design.errors import MlrtInputError
from mlrt_design.study._chunk import INDEX

__all__ = ["LoadedRows", "StudyStore", "write_json_atomically"]

#: cells (rows × columns) up to which `StudyStore.summary_rows` reads a study once into memory
#: (40 MB of floats) instead of column by column from every chunk file
IN_MEMORY_CELLS = 5_000_000

MANIFEST = "study.json"
SUMMARY = "summary.json"
ROWS = "rows"
_CHUNK_RE = re.compile(r"^chunk-(\d{6,})\.parquet$")


def write_json_atomically(path: str | Path, obj: Any) -> Path:
    """Write `obj` as indented JSON (NaN and ±inf refused: JSON has none) atomically."""
    text = json.dumps(obj, indent=2, sort_keys=False, allow_nan=False) + "\n"
    return write_bytes_atomically(path, text.encode("utf-8"))


class StudyStore:
    """Read and write one study folder (see the module docstring for the layout)."""

    def __init__(self, root: str | Path):
        self.root = Path(root)
        self.rows_dir = self.root / ROWS

    # --- folder and manifest -------------------------------------------------------------
    def create(self) -> None:
        """Make the folder (and rows/) or fail with a clear error, before any long work."""
        if self.root.exists() and not self.root.is_dir():
            raise MlrtInputError(f"`--out` must be a directory; got {str(self.root)!r}, which is a file")
        try:
            self.rows_dir.mkdir(parents=True, exist_ok=True)
            with tempfile.TemporaryFile(dir=self.rows_dir):
                pass
        except OSError as exc:
            raise MlrtInputError(
                f"`--out` must be a writable directory; got {str(self.root)!r} ({exc.strerror})"
            ) from None

    @property
    def manifest_path(self) -> Path:
        return self.root / MANIFEST

    @property
    def summary_path(self) -> Path:
        return self.root / SUMMARY

    def read_manifest(self) -> dict[str, Any] | None:
        """The stored study.json, or None when the folder holds no study."""
        try:
            text = self.manifest_path.read_text(encoding="utf-8")
        except FileNotFoundError:
            return None
        try:
            manifest = json.loads(text)
        except json.JSONDecodeError as exc:
            raise MlrtInputError(
                f"`{self.manifest_path}` must be a study manifest (JSON); got unreadable JSON ({exc.msg})"
            ) from None
        if not isinstance(manifest, dict) or "digest" not in manifest:
            raise MlrtInputError(
                f"`{self.manifest_path}` must be a study manifest; got {type(manifest).__name__}"
            )
        return manifest

    def write_manifest(self, manifest: dict[str, Any], digest: str) -> None:
        """Write study.json: the manifest and its digest."""
        write_json_atomically(self.manifest_path, {"digest": digest, **manifest})

    # --- chunks ----------------------------------------------------------------------------
    def chunk_path(self, chunk: int) -> Path:
        return self.rows_dir / f"chunk-{chunk:06d}.parquet"

    def done_chunks(self) -> dict[int, Path]:
        """Chunk number → file, for every chunk written whole."""
        if not self.rows_dir.is_dir():
            return {}
        found = {}
        for path in self.rows_dir.iterdir():
            match = _CHUNK_RE.match(path.name)
            if match:
                found[int(match.group(1))] = path
        return dict(sorted(found.items()))

    def chunk_rows(self, chunk: int) -> int:
        """Rows in a written chunk (from the Parquet footer; the rows are not read)."""
        return pq.ParquetFile(self.chunk_path(chunk)).metadata.num_rows

    def remove_temporaries(self) -> list[Path]:
        """Delete temporaries a killed run left behind (never a finished file)."""
        removed = []
        for folder in (self.root, self.rows_dir):
            if folder.is_dir():
                for path in folder.iterdir():
                    if path.name.startswith(TMP_PREFIX):
                        path.unlink(missing_ok=True)
                        removed.append(path)
        return removed

    def write_chunk(self, chunk: int, table: pa.Table) -> Path:
        """Write a chunk's rows as one Parquet file, atomically."""
        return write_atomically(self.chunk_path(chunk), lambda handle: pq.write_table(table, handle))

    # --- reading -------------------------------------------------------------------------
    def iter_tables(self, columns: Sequence[str] | None = None) -> Iterator[pa.Table]:
        """The written chunks' tables in chunk order (hence by sample index), one at a time."""
        cols = None if columns is None else list(columns)
        for path in self.done_chunks().values():
            yield pq.read_table(path, columns=cols)

    def read_table(self, columns: Sequence[str] | None = None) -> pa.Table:
        """Every written row (or only `columns`; ``index`` is always included), sorted by index."""
        if columns is not None:
            columns = [INDEX, *(c for c in columns if c != INDEX)]
        tables = list(self.iter_tables(columns))
        if not tables:
            return pa.table({INDEX: pa.array([], pa.int64())})
        # a column that is int in one chunk and float in another becomes float
        table = pa.concat_tables(tables, promote_options="permissive")
        return table.sort_by(INDEX).combine_chunks()

    def to_pandas(self, columns: Sequence[str] | None = None):
        """`read_table` as a pandas DataFrame indexed by the sample index."""
        return self.read_table(columns).to_pandas().set_index(INDEX)

    def column(self, name: str) -> np.ndarray:
        """One column in sample order, read from every chunk (no other column is read)."""
        return self.read_table([name]).column(name).to_numpy(zero_copy_only=False)

    def column_names(self) -> list[str]:
        """Column names of the first written chunk (every chunk has the same)."""
        chunks = self.done_chunks()
        if not chunks:
            return [INDEX]
        return pq.ParquetFile(next(iter(chunks.values()))).schema_arrow.names

    def summary_rows(self) -> StudyStore:
        """This store, read once into memory when it fits in `IN_MEMORY_CELLS` (`LoadedRows`).

        A summary reads every column it needs from every chunk: with one small file per chunk,
        those reads (one `pq.read_table` per column per chunk), not the arithmetic, were most of
        a summary's time. A study too large for memory is still read column by column.
        """
        columns = self.column_names()
        rows = sum(self.chunk_rows(c) for c in self.done_chunks())
        return LoadedRows(self) if rows * len(columns) <= IN_MEMORY_CELLS else self


class LoadedRows(StudyStore):
    """A `StudyStore` whose rows are read once (one file read per chunk) and served from memory."""

    def __init__(self, store: StudyStore):
        super().__init__(store.root)
        self._table = store.read_table()

    def iter_tables(self, columns: Sequence[str] | None = None) -> Iterator[pa.Table]:
        yield self._table if columns is None else self._table.select(list(columns))

    def read_table(self, columns: Sequence[str] | None = None) -> pa.Table:
        if columns is None:
            return self._table
        return self._table.select([INDEX, *(c for c in columns if c != INDEX)])

    def column(self, name: str) -> np.ndarray:
        return self._table.column(name).to_numpy(zero_copy_only=False)

    def column_names(self) -> list[str]:
        return self._table.column_names
