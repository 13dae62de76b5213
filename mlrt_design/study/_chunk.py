"""The unit of work: run a task over one chunk of sample indices and return its rows as a table.

The same function runs in-process, in a local pool worker and on a Dask worker, so a chunk's
table is the same object whatever ran it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pyarrow as pa
from threadpoolctl import threadpool_limits

from mlrt_design.study.seeding import Sample

__all__ = ["INDEX", "rows_to_table", "run_chunk"]

#: the column holding the sample index (the engine's, first in every table)
INDEX = "index"

_ARROW = {bool: pa.bool_(), int: pa.int64(), float: pa.float64(), str: pa.string()}


def _scalar(value: Any, key: str, index: int) -> Any:
    # bool before int: bool is an int subclass, and numpy's scalars become Python's
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value)
    raise TypeError(
        f"row of sample {index}: `{key}` must be a scalar (float, int, bool, str or None); "
        f"got {type(value).__name__}"
    )


def rows_to_table(indices: Sequence[int], rows: Sequence[Mapping[str, Any]]) -> pa.Table:
    """A table with the column ``index`` then the rows' keys (in the first row's order).

    Every row must have the same keys. A column's type is that of its first non-None value
    (bool, int64, float64, string); an int in a float column becomes a float, anything else that
    differs from the column's type is an error.
    """
    if not rows:
        return pa.table({INDEX: pa.array([], pa.int64())})
    keys = list(rows[0])
    if INDEX in keys:
        raise TypeError(f"row of sample {indices[0]}: the key `{INDEX}` is the engine's; rename it")
    columns: dict[str, list] = {k: [] for k in keys}
    for index, row in zip(indices, rows, strict=True):
        if not isinstance(row, Mapping):
            raise TypeError(f"task of sample {index} must return a dict; got {type(row).__name__}")
        if list(row) != keys:
            raise TypeError(
                f"row of sample {index} must have the keys of sample {indices[0]} in the same order; "
                f"got {sorted(set(row) ^ set(keys)) or list(row)} different"
            )
        for k in keys:
            columns[k].append(_scalar(row[k], k, index))
    arrays = {INDEX: pa.array(list(indices), pa.int64())}
    for k, values in columns.items():
        kinds = {type(v) for v in values if v is not None}
        if kinds == {int, float}:
            values = [None if v is None else float(v) for v in values]
            kinds = {float}
        if len(kinds) > 1:
            names = ", ".join(sorted(t.__name__ for t in kinds))
            raise TypeError(f"column `{k}` must hold one type in a chunk; got {names}")
        arrays[k] = pa.array(values, _ARROW[kinds.pop()] if kinds else pa.float64())
    return pa.table(arrays)


def run_chunk(task, plan, seed: int, indices: range, points: Sequence[Mapping] | None) -> pa.Table:
    """Rows of `task` for the samples `indices` (with their `points`, or None), as a table.

    BLAS and OpenMP run one thread while a chunk runs: a study's parallelism is its workers, one
    per core, and each worker's default BLAS pool (one thread per core) oversubscribed the cores
    (measured on 200 design-only samples, 2 cores: 2 workers sampled slower than 1). One thread
    also makes every sample's arithmetic the same whichever executor, and how many workers, ran it.
    """
    rows = []
    with threadpool_limits(limits=1):
        for j, index in enumerate(indices):
            point = None if points is None else dict(points[j])
            rows.append(task(plan, Sample(index=index, seed=seed, point=point)))
    return rows_to_table(list(indices), rows)
