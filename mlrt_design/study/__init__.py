"""Studies over many samples: Monte-Carlo tolerance analysis and parameter sweeps.

A study is a pure task ``task(plan, sample) -> row`` run over n samples (or a list of points)
with a seed; sample i draws from ``SeedSequence(seed).spawn(n)[i]`` (`seeding`), so its row
does not depend on the workers. The engine runs it in chunks on an executor — this process, a
local process pool, or an existing Dask cluster — writing one Parquet file per finished chunk
into the study folder, and resumes an interrupted study without recomputing what is there.
`summary` computes the yield with its confidence interval, quantiles, worst samples and a
rank-correlation sensitivity ranking from the files.
"""

import importlib

#: public name → the module defining it; imported on first use, so a worker process that only
#: runs chunks does not import SciPy (the summaries) and starts faster
_HOME = {
    "Study": "definition",
    "default_chunk_size": "definition",
    "StudyResult": "engine",
    "resume": "engine",
    "run_study": "engine",
    "DEFAULT_CONNECT_TIMEOUT": "executors",
    "DaskExecutor": "executors",
    "Executor": "executors",
    "LocalExecutor": "executors",
    "SerialExecutor": "executors",
    "StudyWorkerError": "executors",
    "loopback_cluster": "executors",
    "make_executor": "executors",
    "ProgressInfo": "progress",
    "ProgressTracker": "progress",
    "Sample": "seeding",
    "sample_rng": "seeding",
    "sample_seed_sequence": "seeding",
    "StudyStore": "store",
    "write_json_atomically": "store",
    "YieldEstimate": "summary",
    "all_pass": "summary",
    "quantiles": "summary",
    "sensitivity": "summary",
    "summarize": "summary",
    "worst_samples": "summary",
    "write_summary": "summary",
    "yield_estimate": "summary",
}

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
    "loopback_cluster",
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


def __getattr__(name: str):
    if name in _HOME:
        value = getattr(importlib.import_module(f"mlrt_design.study.{_HOME[name]}"), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'mlrt_design.study' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)
