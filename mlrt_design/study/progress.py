"""Progress of a study: done/total, rate and time left, for a ``progress(done, total, label)`` callback.

The callback has the signature of the command line's progress bar (`mlrt_design.cli._progress`),
so ``Progress()`` can be passed as it is; the label carries the rate and the estimated time
left. Samples already on disk when a study is resumed count as done but not in the rate.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

__all__ = ["ProgressCallback", "ProgressInfo", "ProgressTracker", "format_duration"]

ProgressCallback = Callable[[int, int, str], None]


def format_duration(seconds: float) -> str:
    """``"42 s"``, ``"3 min 05 s"``, ``"2 h 07 min"``; ``"?"`` when unknown."""
    if not math.isfinite(seconds) or seconds < 0:
        return "?"
    s = int(round(seconds))
    if s < 60:
        return f"{s} s"
    if s < 3600:
        return f"{s // 60} min {s % 60:02d} s"
    return f"{s // 3600} h {s % 3600 // 60:02d} min"


@dataclass(frozen=True)
class ProgressInfo:
    """One progress report: samples done of total, rate [samples/s], elapsed and left [s]."""

    done: int
    total: int
    rate: float
    elapsed: float
    eta: float

    @property
    def label(self) -> str:
        """``"2.31 samples/s, 1 min 05 s left"`` (``"starting"`` before the first chunk)."""
        if not math.isfinite(self.rate) or self.rate <= 0:
            return "starting" if self.done < self.total else "done"
        left = "done" if self.done >= self.total else f"{format_duration(self.eta)} left"
        return f"{self.rate:.3g} samples/s, {left}"


class ProgressTracker:
    """Turns "n more samples done" into `ProgressInfo` and passes it to a callback.

    Parameters
    ----------
    total : int
        Samples in the study.
    done : int
        Samples already done when the run starts (a resumed study).
    callback : callable, optional
        ``callback(done, total, label)``; nothing is reported without one.
    clock : callable
        Seconds, monotonic (`time.perf_counter`; replaceable for tests).
    """

    def __init__(
        self, total: int, done: int = 0, callback: ProgressCallback | None = None, clock=time.perf_counter
    ):
        self.total, self.done, self.callback, self.clock = total, done, callback, clock
        self.start_done, self.start = done, clock()
        self.info = self._info()

    def _info(self) -> ProgressInfo:
        elapsed = self.clock() - self.start
        new = self.done - self.start_done
        rate = new / elapsed if new > 0 and elapsed > 0 else math.nan
        eta = (self.total - self.done) / rate if math.isfinite(rate) else math.nan
        return ProgressInfo(self.done, self.total, rate, elapsed, eta)

    def report(self) -> ProgressInfo:
        """Compute the current `ProgressInfo` and pass it to the callback."""
        self.info = self._info()
        if self.callback is not None:
            self.callback(self.info.done, self.info.total, self.info.label)
        return self.info

    def advance(self, samples: int) -> ProgressInfo:
        """`samples` more are done; report."""
        self.done += samples
        return self.report()
