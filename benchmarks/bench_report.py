"""Wall time of `mlrt-design report` on the default configuration (target ≤ 30 s warm).

    python benchmarks/bench_report.py            # warm: 3 runs after one that fills the result cache
    python benchmarks/bench_report.py --no-result-cache   # 3 runs computing every result
    python benchmarks/bench_report.py --cold     # 1 run with an empty cache (fresh machine)
    python benchmarks/bench_report.py --render   # collect once, then time the rendering alone

Each run is the console command in a fresh process (imports included) writing into a
temporary folder; prints every wall time, the median and the target ratio. Warm: the compiled
functions, field models and the report's cached results (calibration, coupling analysis, tuned
design: `mlrt_design._resultcache`) are on disk, as on a second `mlrt-design report` of the same
configuration, data and code; a first, untimed run fills the cache. --no-result-cache
(``MLRT_DESIGN_RESULT_CACHE=off``): the compiled code cached, every result computed (a changed
configuration). --cold: an empty cache folder, everything built and computed. --render collects
the default configuration once in this process and times `build_report_files` (figures drawn,
view-models built, templates rendered; nothing computed) --runs times: the share of the
report's wall time that presentation costs.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

TARGET_S = 30.0


def one_run(env: dict[str, str]) -> float:
    """Wall time [s] of one `mlrt-design report` in a fresh process."""
    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        proc = subprocess.run(
            [sys.executable, "-m", "mlrt_design.cli", "report", "--out", out],
            env=env,
            capture_output=True,
            text=True,
        )
        wall = time.perf_counter() - start
    if proc.returncode not in (0, 1):
        sys.exit(f"mlrt-design report failed ({proc.returncode}): {proc.stderr.strip().splitlines()[-1:]}")
    return wall


def render_runs(runs: int) -> None:
    from mlrt_design.config import Config
    from mlrt_design.report import build_report_files, collect
    from mlrt_design.report.content import build_document
    from mlrt_design.report.figures import render_figures
    from mlrt_design.report.render import to_html, to_markdown

    start = time.perf_counter()
    data = collect(Config(), parallel=None)
    collect_s = time.perf_counter() - start
    total, figures, documents = [], [], []
    for _ in range(runs):
        t = time.perf_counter()
        build_report_files(data, generated="bench")
        total.append(time.perf_counter() - t)
        t = time.perf_counter()
        drawn = render_figures(data)
        figures.append(time.perf_counter() - t)
        t = time.perf_counter()
        doc = build_document(data, drawn, generated="bench", config_source="bench")
        to_html(doc), to_markdown(doc)
        documents.append(time.perf_counter() - t)
    med = statistics.median
    print(f"collect (design, checks, {len(data.paper.runs)} runs, coupling) {collect_s:.1f} s, once")
    print(
        f"build_report_files median {med(total):.2f} s over {runs} runs: figures {med(figures):.2f} s, "
        f"view-models + templates {med(documents) * 1e3:.0f} ms"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cold", action="store_true", help="one run with an empty MLRT_DESIGN_CACHE")
    parser.add_argument(
        "--no-result-cache", action="store_true", help="every result computed (MLRT_DESIGN_RESULT_CACHE=off)"
    )
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--render", action="store_true", help="time the rendering of collected data alone")
    args = parser.parse_args()
    if args.render:
        os.environ.setdefault("MPLBACKEND", "Agg")
        render_runs(args.runs)
        return
    env = dict(os.environ, MPLBACKEND="Agg")
    if args.cold:
        with tempfile.TemporaryDirectory() as cache:
            env["MLRT_DESIGN_CACHE"] = cache
            times = [one_run(env)]
        label = "cold cache"
    elif args.no_result_cache:
        env["MLRT_DESIGN_RESULT_CACHE"] = "off"
        times = [one_run(env) for _ in range(args.runs)]
        label = "compiled code cached, result cache off"
    else:
        fill = one_run(env)
        print(f"first run (fills the result cache where it is empty): {fill:.1f} s")
        times = [one_run(env) for _ in range(args.runs)]
        label = "warm cache (results cached)"
    median = statistics.median(times)
    print(f"mlrt-design report, default configuration, {label}, {os.cpu_count()} CPUs")
    print("runs [s]: " + ", ".join(f"{t:.1f}" for t in times))
    print(f"median {median:.1f} s; target {TARGET_S:.0f} s; median/target = {median / TARGET_S:.2f}")


if __name__ == "__main__":
    main()
