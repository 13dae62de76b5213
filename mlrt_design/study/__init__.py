"""Studies over many samples: Monte-Carlo tolerance analysis and parameter sweeps.

A study is a pure task ``task(plan, sample) -> row`` run over n samples (or a list of points)
with a seed; sample i draws from ``SeedSequence(seed).spawn(n)[i]`` (`seeding`), so its row
does not depend on the workers. The engine runs it in chunks on an executor — this process, a
local process pool, or an existing Dask cluster — writing one Parquet file per finished chunk
into the study folder, and resumes an interrupted study without recomputing what is there.
`summary` computes the yield with its confidence interval, quantiles, worst samples and a
rank-correlation sensitivity ranking from the files.
"""

from mlrt_design.study.definition import Study, default_chunk_size
from mlrt_design.study.engine import StudyResult, resume, run_study
from mlrt_design.study.executors import (
    DEFAULT_CONNECT_TIMEOUT,
    DaskExecutor,
    Executor,
    LocalExecutor,
    SerialExecutor,
    StudyWorkerError,
    make_executor,
)
from mlrt_design.study.progress import ProgressInfo, ProgressTracker
from mlrt_design.study.seeding import Sample, sample_rng, sample_seed_sequence
from mlrt_design.study.store import StudyStore, write_json_atomically
from mlrt_design.study.summary import (
    YieldEstimate,
    all_pass,
    quantiles,
    sensitivity,
    summarize,
    worst_samples,
    write_summary,
    yield_estimate,
)

__all__ = [
    "DEFAULT_CONNECT_TIMEOUT",
    "DaskExecutor",
    "Executor",
    "LocalExecutor",
    "ProgressInfo",
    "ProgressTracker",
    "Sample",
    "SerialExecutor",
    "Study",
    "StudyResult",
    "StudyStore",
    "StudyWorkerError",
    "YieldEstimate",
    "all_pass",
    "default_chunk_size",
    "make_executor",
    "quantiles",
    "resume",
    "run_study",
    "sample_rng",
    "sample_seed_sequence",
    "sensitivity",
    "summarize",
    "worst_samples",
    "write_json_atomically",
    "write_summary",
    "yield_estimate",
]
