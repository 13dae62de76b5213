"""`mlrt-design montecarlo`: the yield of built tables under the nominal design.

Writes into --out DIR: study.json, one Parquet file of rows per chunk (``rows.csv`` too with
--csv), summary.json, and figures/distributions.png and figures/sensitivity.png. Exit 0 when
the yield (the fraction of samples passing every check) is at least --min-yield, 1 when it is
not, 2 on bad input (including an unreachable --scheduler, within 15 s).
"""

from __future__ import annotations

import argparse

#: the yield a study must reach for exit 0 when --min-yield is not given
DEFAULT_MIN_YIELD = 0.95


def _names(text: str) -> list[str]:
    return [x.strip() for x in text.split(",") if x.strip()]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from mlrt_design.cli import add_config_option, add_executor_options

    add_config_option(parser)
    parser.add_argument("-n", "--samples", type=int, default=200, help="number of built tables (default 200)")
    where = parser.add_mutually_exclusive_group(required=True)
    where.add_argument("--out", metavar="DIR", help="a new study folder")
    where.add_argument(
        "--resume", metavar="DIR", help="finish the study in DIR without recomputing its chunks"
    )
    parser.add_argument(
        "--experiments",
        metavar="LIST",
        default="",
        help="comma-separated experiments simulated on every table (e.g. track1-complex,circle); default none",
    )
    parser.add_argument(
        "--controllers", metavar="LIST", default="M4", help="controllers of the experiments (default M4)"
    )
    parser.add_argument(
        "--seed", type=int, default=None, help="seed of the samples (default simulation.seed)"
    )
    parser.add_argument(
        "--chunk-size", type=int, default=None, help="samples per chunk (default: about 100 chunks)"
    )
    parser.add_argument(
        "--min-yield",
        type=float,
        default=DEFAULT_MIN_YIELD,
        help=f"exit 1 when the yield is below this fraction (default {DEFAULT_MIN_YIELD})",
    )
    parser.add_argument("--no-lifted", action="store_true", help="skip the lifted ILC norms (faster)")
    parser.add_argument("--csv", action="store_true", help="also write every row to rows.csv")
    parser.add_argument("--no-figures", action="store_true", help="do not draw the figures")
    add_executor_options(parser, "the built tables")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def _write_figures(result) -> list:
    from mlrt_design._atomic import write_atomically

    folder = result.out / "figures"
    folder.mkdir(exist_ok=True)
    written = []
    for name, fig in (
        ("distributions", result.plot_distributions()),
        ("sensitivity", result.plot_sensitivity()),
    ):
        written.append(
            write_atomically(
                folder / f"{name}.png", lambda handle, fig=fig: fig.savefig(handle, format="png", dpi=110)
            )
        )
    return written


def _write_csv(result) -> None:
    from mlrt_design._atomic import write_bytes_atomically

    write_bytes_atomically(result.out / "rows.csv", result.to_pandas().to_csv().encode("utf-8"))


def _check_request(args: argparse.Namespace) -> None:
    """The checks `robustness.montecarlo_study` makes of the sample count and the names, made
    here (the registries are cheap to import) before any worker process starts."""
    from mlrt_design import _validate as v
    from mlrt_design.config.controllers import check_runs

    v.positive_int("n", args.samples)
    check_runs(_names(args.experiments), _names(args.controllers))


#: the module of the study's task, which local workers import as they start
TASK_MODULE = "mlrt_design.robustness.montecarlo"


def run(args: argparse.Namespace) -> int:
    import sys

    from mlrt_design import _validate as v
    from mlrt_design.cli._progress import Progress
    from mlrt_design.config import load_config
    from mlrt_design.study import make_executor

    v.in_range("--min-yield", args.min_yield, 0.0, 1.0)
    if not args.resume:
        _check_request(args)
    executor = make_executor(
        workers=args.workers,
        scheduler=args.scheduler,
        timeout=args.connect_timeout,
        preload=(TASK_MODULE,),
    )
    progress = None if args.quiet else Progress()
    # opened here, before the nominal model is built, so an unreachable scheduler is reported at
    # once (the engine's own `with` inside does not open it again), and local workers start and
    # import the task's module while this process imports it and builds the nominal model
    with executor:
        from mlrt_design.robustness import resume_montecarlo, run_montecarlo

        if args.resume:
            result = resume_montecarlo(args.resume, executor=executor, progress=progress)
        else:
            config = load_config(args.config)
            result = run_montecarlo(
                config,
                args.samples,
                out=args.out,
                experiments=_names(args.experiments),
                controllers=_names(args.controllers),
                seed=args.seed,
                chunk_size=args.chunk_size,
                lifted=not args.no_lifted,
                executor=executor,
                progress=progress,
            )
    if args.csv:
        _write_csv(result)
    if not args.no_figures:
        _write_figures(result)
    s = result.summary
    y = s["yield"]
    print(
        f"yield {y['fraction']:.4f} ({y['passed']}/{y['n']}; {y['confidence']:.0%} {y['method']} CI "
        f"{y['low']:.4f}–{y['high']:.4f}); summary in {result.out / 'summary.json'}"
    )
    for name, c in s["checks"].items():
        if c["passed"] < s["samples"]:
            ranking = s["sensitivity"].get(name, {}).get("ranking", [])
            top = next((r for r in ranking if r["rho"] is not None), None)
            driver = f"; driven most by {top['input']} (ρ = {top['rho']:+.2f})" if top else ""
            print(f"  {name}: {c['passed']}/{s['samples']} pass{driver}")
    if y["fraction"] < args.min_yield:
        print(
            f"mlrt-design montecarlo: yield {y['fraction']:.4f} is below --min-yield {args.min_yield:g}",
            file=sys.stderr,
        )
        return 1
    return 0
