"""A study: a pure task function, a plan, n samples (or a list of points) and a seed.

The task is called as ``task(plan, sample)`` for every sample and returns one flat row (a dict of
scalars: float, int, bool, str, or None for a missing value). It must not mutate the plan and
must draw its random numbers from ``sample.rng`` only; then a row depends on (plan, seed,
index, point) alone, which is what makes results independent of the workers.

Samples are grouped into chunks of consecutive indices, the unit of work sent to a worker and
of the output store (one file per chunk). The chunking depends on the study alone, never on
the executor.
"""

from __future__ import annotations

import hashlib
import json
import math
import pickle
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from mlrt_design._validate import fail, positive_int
from mlrt_design.study.seeding import Sample

__all__ = ["MANIFEST_FORMAT", "Study", "Task", "default_chunk_size"]

#: the format tag of study.json; a change of layout changes it
MANIFEST_FORMAT = "mlrt-design study 1"

Task = Callable[[Any, Sample], Mapping[str, Any]]

_MAX_CHUNK = 64


def default_chunk_size(n: int) -> int:
    """Samples per chunk when the study does not say: about 100 chunks, at most 64 samples each.

    Large enough to amortise the per-task overhead (tens of ms on Dask) and a worker's warm-up,
    small enough that an interrupted study loses little and two workers stay busy to the end.
    """
    return max(1, min(_MAX_CHUNK, math.ceil(n / 100)))


def _task_name(task: Callable) -> str:
    return f"{getattr(task, '__module__', '?')}:{getattr(task, '__qualname__', repr(task))}"


def _json_text(value: Any) -> str:
    return json.dumps(value, sort_keys=True, separators=(",", ":"), allow_nan=False)


@dataclass(frozen=True)
class Study:
    """The definition of a study; everything the engine needs to run or resume it.

    Parameters
    ----------
    task : callable
        ``task(plan, sample) -> dict``, a module-level function (the local pool pickles it by
        name); the row must not contain the key ``"index"`` (the engine adds it).
    plan : object
        What every sample shares (for example the designed controller and the nominal model);
        picklable, sent once to each worker.
    n : int, optional
        Number of samples (Monte Carlo). Exactly one of `n` and `points` is given.
    points : sequence of dict, optional
        One dict of JSON scalars per sample (a sweep grid); stored in study.json.
    seed : int
        Seed of every sample's stream (`seeding.sample_seed_sequence`).
    chunk_size : int, optional
        Samples per chunk; `default_chunk_size(n)` when omitted.
    definition : mapping
        JSON-serialisable description written to study.json and hashed into the digest (for
        example the configuration's digest and the tolerances), so that resuming with a
        different study is refused and a study can be rebuilt from its folder.
    plan_digest : str, optional
        Fingerprint of the plan; default ``plan.digest()`` when the plan has one, else the
        SHA-256 of its pickle.
    """

    task: Task
    plan: Any
    n: int | None = None
    points: Sequence[Mapping[str, Any]] | None = None
    seed: int = 0
    chunk_size: int | None = None
    definition: Mapping[str, Any] = field(default_factory=dict)
    plan_digest: str | None = None

    def __post_init__(self) -> None:
        if not callable(self.task):
            fail("task", "a callable task(plan, sample) -> dict", self.task)
        if (self.n is None) == (self.points is None):
            fail("n, points", "exactly one given (n samples or a list of points)", (self.n, self.points))
        if self.points is not None:
            points = tuple(self.points)
            if not points:
                fail("points", "a non-empty list of dicts", self.points)
            for i, point in enumerate(points):
                if not isinstance(point, Mapping) or not all(isinstance(k, str) for k in point):
                    fail(f"points[{i}]", "a dict with string keys", point)
                try:
                    _json_text(dict(point))
                except (TypeError, ValueError):
                    fail(f"points[{i}]", "a dict of finite JSON scalars", point)
            object.__setattr__(self, "points", tuple(dict(p) for p in points))
        else:
            positive_int("n", self.n)
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            fail("seed", "an integer >= 0", self.seed)
        if self.chunk_size is None:
            object.__setattr__(self, "chunk_size", default_chunk_size(self.size))
        positive_int("chunk_size", self.chunk_size)
        try:
            _json_text(dict(self.definition))
        except (TypeError, ValueError):
            fail(
                "definition",
                "a JSON-serialisable dict (finite numbers, strings, lists, dicts)",
                self.definition,
            )
        if self.plan_digest is None:
            digest = getattr(self.plan, "digest", None)
            if callable(digest):
                text = str(digest())
            else:
                try:
                    text = hashlib.sha256(pickle.dumps(self.plan, protocol=5)).hexdigest()
                except (pickle.PicklingError, TypeError, AttributeError) as exc:
                    fail(
                        "plan_digest",
                        "given when the plan has no digest() and cannot be pickled",
                        None,
                        f"{type(self.plan).__name__}: {exc}; only the in-process executor can run such a plan",
                    )
            object.__setattr__(self, "plan_digest", text)

    @property
    def size(self) -> int:
        """Number of samples."""
        return self.n if self.points is None else len(self.points)

    @property
    def n_chunks(self) -> int:
        """Number of chunks."""
        return math.ceil(self.size / self.chunk_size)

    def chunk_range(self, chunk: int) -> range:
        """Sample indices of chunk `chunk` (0-based, consecutive)."""
        start = chunk * self.chunk_size
        return range(start, min(start + self.chunk_size, self.size))

    def chunk_points(self, chunk: int) -> tuple[dict[str, Any], ...] | None:
        """The points of chunk `chunk` (None for a Monte-Carlo study)."""
        if self.points is None:
            return None
        r = self.chunk_range(chunk)
        return tuple(self.points[r.start : r.stop])

    def manifest(self) -> dict[str, Any]:
        """The study's definition as stored in study.json (JSON types only)."""
        return {
            "format": MANIFEST_FORMAT,
            "task": _task_name(self.task),
            "plan_digest": self.plan_digest,
            "seed": self.seed,
            "size": self.size,
            "chunk_size": self.chunk_size,
            "points": None if self.points is None else list(self.points),
            "definition": dict(self.definition),
        }

    def digest(self) -> str:
        """SHA-256 of the canonical JSON of `manifest()`."""
        return hashlib.sha256(_json_text(self.manifest()).encode()).hexdigest()
