"""Toy tasks of tests/test_study_engine.py, in a module of their own.

Worker processes (the local pool's and Dask's) import a task by name; this module imports only
numpy, so a worker starts in about a second instead of importing the test module's SciPy and
pytest.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np


def toy_task(plan, sample):
    """A row from 4000 normal draws: statistics, a margin, a pass/fail, an int and a string."""
    rng = sample.rng
    x = rng.normal(plan["mu"], 1.0, size=4000)
    gain = rng.uniform(0.5, 1.5)
    s = np.sort(x)
    spectrum = np.abs(np.fft.rfft(x))
    margin = plan["limit"] - gain * abs(float(s[-40]))
    if plan.get("calls"):
        with open(plan["calls"], "a") as handle:
            handle.write(f"{sample.index}\n")
    row = {
        "gain": float(gain),
        "mean": float(x.mean()),
        "p99": float(s[-40]),
        "peak": float(spectrum[1:].max()),
        "margin": margin,
        "ok": margin > 0,
        "count": int((x > 2).sum()),
        "tag": "hi" if gain > 1 else "lo",
    }
    if sample.point is not None:
        row.update({f"point_{k}": v for k, v in sample.point.items()})
    return row


def crash_once_task(plan, sample):
    """`toy_task`, except that the worker running sample `crash_index` dies the first time."""
    if sample.index == plan["crash_index"] and not os.path.exists(plan["marker"]):
        Path(plan["marker"]).write_text(str(os.getpid()))
        os._exit(13)
    return toy_task(plan, sample)


def failing_task(plan, sample):
    """Raises on sample `plan["bad"]`: a bug in a task, which the engine must not hide."""
    if sample.index == plan["bad"]:
        raise ZeroDivisionError(f"sample {sample.index}")
    return {"x": float(sample.index)}


def pid_task(plan, sample):
    """The worker's process id and the plan's tag: which process ran a sample, for which study."""
    return {"pid": os.getpid(), "tag": plan["tag"]}


def modules_task(plan, sample):
    """Whether module `plan["module"]` was imported in the worker before this sample ran."""
    import sys

    return {"loaded": plan["module"] in sys.modules}
