"""Run a study into its output folder, chunk by chunk, and resume it after an interruption.

`run_study` writes study.json first, then one Parquet file per finished chunk as the executor
hands it back (the driver keeps no rows). `resume` checks that the folder holds the same study
(same digest) and runs only the chunks that are missing. Because every sample draws from its
own index's stream (`seeding`), the table read back is the same whatever ran which chunk.
"""

from __future__ import annotations

import contextlib
import time
from dataclasses import dataclass
from pathlib import Path

import pyarrow as pa

from mlrt_design.errors import MlrtInputError
from mlrt_design.study.definition import Study
from mlrt_design.study.executors import Executor, SerialExecutor
from mlrt_design.study.progress import ProgressCallback, ProgressTracker
from mlrt_design.study.store import StudyStore

__all__ = ["StudyResult", "resume", "run_study"]


@dataclass(frozen=True)
class StudyResult:
    """What a run did: the folder, the study's digest, samples in all and computed now, time [s]."""

    out: Path
    digest: str
    size: int
    computed: int
    reused: int
    elapsed: float
    executor: str

    @property
    def store(self) -> StudyStore:
        return StudyStore(self.out)

    def table(self, columns=None) -> pa.Table:
        """Every row, sorted by sample index (read from the folder)."""
        return self.store.read_table(columns)

    def to_pandas(self, columns=None):
        """`table` as a pandas DataFrame indexed by the sample index."""
        return self.store.to_pandas(columns)


def _differences(stored: dict, wanted: dict) -> str:
    keys = sorted(k for k in set(stored) | set(wanted) if k != "digest" and stored.get(k) != wanted.get(k))
    if "definition" in keys:
        a, b = stored.get("definition") or {}, wanted.get("definition") or {}
        sub = sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))
        keys = [k for k in keys if k != "definition"] + [f"definition.{k}" for k in sub]
    return ", ".join(keys) or "digest"


def run_study(
    study: Study,
    out: str | Path,
    *,
    executor: Executor | None = None,
    progress: ProgressCallback | None = None,
    resume: bool = False,
) -> StudyResult:
    """Run `study`, writing its rows into `out`.

    Parameters
    ----------
    study : Study
        The task, plan, samples and seed.
    out : path
        The study folder (created). It must not hold another study; with ``resume=True`` it may
        hold this one, and only the missing chunks are run.
    executor : Executor, optional
        Where the chunks run; default in this process (`SerialExecutor`).
    progress : callable, optional
        ``progress(done, total, label)`` after each chunk, the label with rate and time left.
    resume : bool
        Continue a study already in `out` (same digest) instead of refusing the folder.

    Returns
    -------
    StudyResult
        The folder and counts; `StudyResult.table()` reads the rows back.

    Raises
    ------
    MlrtInputError
        `out` holds a different study, or holds this one and `resume` is False.
    """
    executor = executor if executor is not None else SerialExecutor()
    store = StudyStore(out)
    store.create()
    manifest, digest = study.manifest(), study.digest()
    stored = store.read_manifest()
    if stored is not None:
        if stored.get("digest") != digest:
            raise MlrtInputError(
                f"`--out` must be a new folder or hold this same study; got {str(store.root)!r}, which holds "
                f"a different study (differs in: {_differences(stored, manifest)})"
            )
        if not resume:
            raise MlrtInputError(
                f"`--out` must be a new folder; got {str(store.root)!r}, which already holds this study "
                f"(resume it instead)"
            )
        store.remove_temporaries()
    else:
        if store.done_chunks():
            raise MlrtInputError(
                f"`--out` must be a new folder or a study folder; got {str(store.root)!r}, which has "
                f"chunk files but no {store.manifest_path.name} (rows of an unknown study)"
            )
        store.write_manifest(manifest, digest)

    done = store.done_chunks()
    for chunk in done:
        expected = len(study.chunk_range(chunk))
        if chunk >= study.n_chunks or store.chunk_rows(chunk) != expected:
            raise MlrtInputError(
                f"`{store.chunk_path(chunk)}` must hold {expected} rows of chunk {chunk}; got "
                f"{store.chunk_rows(chunk) if chunk < study.n_chunks else 'a chunk the study does not have'}"
            )
    todo = [c for c in range(study.n_chunks) if c not in done]
    reused = sum(len(study.chunk_range(c)) for c in done)
    tracker = ProgressTracker(study.size, reused, progress)
    start = time.perf_counter()
    computed = 0
    tracker.report()
    if todo:
        # closing(): an exception here (Ctrl-C, a failed write) stops the executor's generator
        # at once, which cancels the chunks in flight, instead of when it is garbage-collected
        with executor, contextlib.closing(executor.execute(study, todo)) as finished:
            for chunk, table in finished:
                store.write_chunk(chunk, table)
                computed += table.num_rows
                tracker.advance(table.num_rows)
            name = executor.describe()
    else:
        name = "nothing to run"
    return StudyResult(store.root, digest, study.size, computed, reused, time.perf_counter() - start, name)


def resume(
    out: str | Path,
    study: Study,
    *,
    executor: Executor | None = None,
    progress: ProgressCallback | None = None,
) -> StudyResult:
    """Finish the study in `out` without recomputing its written chunks.

    `study` must be the same study (its digest is checked against study.json): rebuild it from
    the manifest's ``definition`` (`StudyStore(out).read_manifest()`). Raises `MlrtInputError`
    when `out` holds no study or a different one.
    """
    store = StudyStore(out)
    if not store.root.is_dir() or store.read_manifest() is None:
        raise MlrtInputError(f"`--resume` must be a study folder (with study.json); got {str(out)!r}")
    return run_study(study, out, executor=executor, progress=progress, resume=True)
