"""Per-sample execution time of an exported controller in C, its trial-boundary update, its size.

`time_export(folder, samples, warmup)` builds a timing harness (`HARNESS`) against the static
library of an export folder (its Makefile, `csource.CFLAGS` unless `cflags` is given) and runs
`samples` samples of the nominal pose with seeded sensor noise (xorshift, ±0.5 µm) after `warmup`
samples (caches, branch predictors and the page tables warm; the trial memory touched). Each
mlrt_step and each mlrt_trial_boundary is timed with clock_gettime(CLOCK_MONOTONIC); the process
runs pinned to one core (sched_setaffinity) and, with ``realtime=True`` where allowed, at
SCHED_FIFO priority. A sample during which the process was involuntarily switched out
(getrusage's ru_nivcsw grew) is flagged: on a shared machine those are pre-emption by other
processes, not the code. `library_size` gives the text/data/bss of the static library's objects.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mlrt_design.errors import MlrtInputError
from mlrt_design.export.csource import CFLAGS

__all__ = ["HARNESS", "Timing", "time_export", "library_size", "TARGET_P999_S"]

#: the real-time target: 99.9th percentile of the per-sample time ≤ 2 % of the 1 ms period [s]
TARGET_P999_S = 20e-6

#: the harness's C source: argv samples, warm-up, gap [m], log file; logs "time preempted" per
#: step, then "boundary" and one line per trial boundary
HARNESS = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include <sys/resource.h>
#include "mlrt_controller.h"

/* involuntary context switches of the process so far: a sample during which it grew was pre-empted */
static long preemptions(void) {
    struct rusage r;
    getrusage(RUSAGE_SELF, &r);
    return r.ru_nivcsw;
}

static double now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* xorshift noise in [-0.5, 0.5) (the timing does not depend on its distribution) */
static unsigned long long seed = 88172645463325252ULL;
static double noise(void) {
    seed ^= seed << 13; seed ^= seed >> 7; seed ^= seed << 17;
    return (double)(seed >> 11) / 9007199254740992.0 - 0.5;
}

int main(int argc, char **argv) {
    static mlrt_state s;
    mlrt_output out;
    casadi_real raw[MLRT_N_AXES * MLRT_N_RAW], ref[MLRT_N_AXES], y0[MLRT_N_AXES], u0[MLRT_N_AXES];
    long n = atol(argv[1]), warm = atol(argv[2]), i, k = 0, nb = 0;
    double gap = atof(argv[3]), t0, *dt = malloc(sizeof(double) * (size_t)n);
    double *db = malloc(sizeof(double) * (size_t)(n / MLRT_N_TRIAL + 2));
    char *pre = malloc((size_t)n), *preb = malloc((size_t)(n / MLRT_N_TRIAL + 2));
    long c0;
    int a, j;
    FILE *f;
    if (argc != 5) return 2;
    f = fopen(argv[4], "w");
    for (a = 0; a < MLRT_N_AXES; ++a) { ref[a] = (a == 2) ? gap : 0; y0[a] = ref[a]; u0[a] = 0; }
    if (mlrt_init(&s, 4, y0, u0)) return 1;
#ifdef MLRT_LEARNING_VALUES
    {   /* norm-optimal: M4's operators from the export's data file (run in the export folder) */
        static casadi_real data[MLRT_LEARNING_VALUES];
        if (mlrt_load_learning(MLRT_LEARNING_FILE, 4, data) || mlrt_set_learning(&s, data)) return 3;
    }
#endif
    for (i = -warm; i < n; ++i) {
        for (a = 0; a < MLRT_N_AXES; ++a)
            for (j = 0; j < MLRT_N_RAW; ++j) raw[a * MLRT_N_RAW + j] = ref[a] + 1e-6 * noise();
        c0 = preemptions();
        t0 = now();
        if (mlrt_step(&s, k, raw, ref, &out)) return 1;
        if (i >= 0) { dt[i] = now() - t0; pre[i] = preemptions() != c0; }
        if (++k == MLRT_N_TRIAL) {
            k = 0;
            c0 = preemptions();
            t0 = now();
            if (mlrt_trial_boundary(&s)) return 1;
            if (i >= 0) { db[nb] = now() - t0; preb[nb++] = preemptions() != c0; }
        }
    }
    for (i = 0; i < n; ++i) fprintf(f, "%.9e %d\n", dt[i], pre[i]);
    fprintf(f, "boundary\n");
    for (i = 0; i < nb; ++i) fprintf(f, "%.9e %d\n", db[i], preb[i]);
    fclose(f);
    printf("%.17g\n", (double)out.currents[0]);
    return 0;
}
"""


@dataclass(frozen=True)
class Timing:
    """Measured times of the exported controller's per-sample step and trial boundary.

    A call was pre-empted when the process's involuntary context switches grew during it.

    Attributes
    ----------
    step : numpy.ndarray
        Time of every per-sample call [s].
    step_preempted : numpy.ndarray
        Boolean, per sample: the call was pre-empted.
    boundary : numpy.ndarray
        Time of every trial-boundary call [s].
    boundary_preempted : numpy.ndarray
        Boolean, per boundary: the call was pre-empted.
    cflags : tuple[str, ...]
        The compiler flags the harness was built with.
    core : int or None
        The core the harness was pinned to; None: not pinned.
    realtime : bool
        SCHED_FIFO was asked for and is allowed here (the harness's own attempt is not
        visible to the caller).
    """

    step: np.ndarray
    step_preempted: np.ndarray
    boundary: np.ndarray
    boundary_preempted: np.ndarray
    cflags: tuple[str, ...]
    core: int | None
    realtime: bool

    def summary(self) -> dict:
        """Median, 99.9th percentile and worst [µs] of all samples and of the samples not pre-empted."""
        clean = self.step[~self.step_preempted]
        return {
            "samples": int(self.step.size),
            "cflags": " ".join(self.cflags),
            "pinned_core": self.core,
            "realtime_priority": self.realtime,
            "step_us": _stats(self.step),
            "step_not_preempted_us": _stats(clean),
            "preempted_samples": int(self.step_preempted.sum()),
            "boundary_us": _stats(self.boundary),
            "boundary_not_preempted_us": _stats(self.boundary[~self.boundary_preempted]),
            "boundary_preempted": int(self.boundary_preempted.sum()),
            "target_p999_us": 1e6 * TARGET_P999_S,
            "target_met": bool(np.quantile(self.step, 0.999) <= TARGET_P999_S),
        }


def _stats(x: np.ndarray) -> dict:
    if x.size == 0:
        return {"n": 0}
    return {
        "n": int(x.size),
        "median": 1e6 * float(np.median(x)),
        "p99": 1e6 * float(np.quantile(x, 0.99)),
        "p99.9": 1e6 * float(np.quantile(x, 0.999)),
        "worst": 1e6 * float(np.max(x)),
    }


def _cc() -> str:
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if not cc:
        raise MlrtInputError("no C compiler: set CC or install cc")
    return cc


def _make(folder: Path, cflags: tuple[str, ...]) -> None:
    proc = subprocess.run(
        ["make", "-B", "-C", str(folder), f"CFLAGS={' '.join(cflags)}", "libmlrt_controller.a"],
        capture_output=True,
        text=True,
    )
    if proc.returncode:
        raise MlrtInputError(
            f"the export in {folder} did not build with {' '.join(cflags)}:\n{proc.stderr[-2000:]}"
        )


def library_size(folder: str | Path, cflags: tuple[str, ...] = CFLAGS) -> dict:
    """text, data and bss [bytes] of the static library's objects built with `cflags` (``size -t``)."""
    folder = Path(folder)
    _make(folder, cflags)
    proc = subprocess.run(
        ["size", "-t", str(folder / "libmlrt_controller.a")], capture_output=True, text=True
    )
    if proc.returncode:
        return {"text": None, "data": None, "bss": None}
    text, data, bss = (int(x) for x in proc.stdout.strip().splitlines()[-1].split()[:3])
    return {"text": text, "data": data, "bss": bss}


def time_export(
    folder: str | Path,
    samples: int = 100_000,
    warmup: int = 4000,
    *,
    gap: float,
    cflags: tuple[str, ...] = CFLAGS,
    realtime: bool = False,
) -> Timing:
    """Time the export in `folder` (module docstring); gap: the nominal air gap z [m] of the pose."""
    folder = Path(folder)
    _make(folder, cflags)
    (folder / "bench.c").write_text(HARNESS)
    exe = folder / "mlrt_bench"
    proc = subprocess.run(
        [_cc(), *cflags, "bench.c", "libmlrt_controller.a", "-o", str(exe), "-lm"],
        capture_output=True,
        text=True,
        cwd=folder,
    )
    if proc.returncode:
        raise MlrtInputError(f"the timing harness did not build:\n{proc.stderr[-2000:]}")
    core = None
    try:
        core = sorted(os.sched_getaffinity(0))[-1]
    except (AttributeError, OSError):
        pass

    def pinned():
        if core is not None:
            os.sched_setaffinity(0, {core})
        if realtime:
            try:
                os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(10))
            except (AttributeError, OSError, PermissionError):
                pass

    log = folder / "times.txt"
    subprocess.run(
        [str(exe), str(int(samples)), str(int(warmup)), repr(float(gap)), str(log)],
        check=True,
        capture_output=True,
        cwd=folder,  # the norm-optimal operators' file is read from the export folder
        preexec_fn=pinned,
    )
    steps, bounds = log.read_text().split("boundary\n")
    s = np.array([float(v) for v in steps.split()]).reshape(-1, 2)
    b = np.array([float(v) for v in bounds.split()]).reshape(-1, 2)
    log.unlink()
    return Timing(s[:, 0], s[:, 1] > 0, b[:, 0], b[:, 1] > 0, tuple(cflags), core, _fifo_ok(realtime))


def _fifo_ok(realtime: bool) -> bool:
    """Whether SCHED_FIFO is allowed here (the child's own attempt is not visible to the parent)."""
    if not realtime:
        return False
    try:
        return os.sched_get_priority_max(os.SCHED_FIFO) > 0 and os.geteuid() == 0
    except (AttributeError, OSError):
        return False
