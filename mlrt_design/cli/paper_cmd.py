"""`mlrt-design paper`: all 32 controller × experiment runs, the publication's tables and figures."""

from __future__ import annotations

import argparse
import sys


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from mlrt_design.cli import add_as_measured_option, add_config_option

    add_config_option(parser)
    add_as_measured_option(parser)
    parser.add_argument(
        "--out", metavar="DIR", default="paper-results", help="output folder (default: paper-results)"
    )
    parser.add_argument(
        "--json", action="store_true", help='print {"runs": [...]} as JSON instead of the tables'
    )


def run(args: argparse.Namespace) -> int:

    from mlrt_design._atomic import check_output_dir, write_files_atomically
    from mlrt_design.cli._progress import Progress
    from mlrt_design.config import load_config
    from mlrt_design.errors import SimulationDiverged
    from mlrt_design.sim import run_paper_suite

    out = check_output_dir(args.out)  # before the 32 runs, not after them
    config = load_config(args.config)
    paper = run_paper_suite(config, progress=Progress(), as_measured=args.as_measured)
    files = paper.files()
    write_files_atomically(out, files)  # all or nothing; MlrtInputError if not writable
    print(paper.to_json() if args.json else paper.to_markdown(), end="" if not args.json else "\n")
    print(f"wrote {len(files)} files to {out}/", file=sys.stderr)
    if paper.diverged:
        names = ", ".join(f"{r.controller} {r.scenario} (t = {r.diverged_at:.3f} s)" for r in paper.diverged)
        raise SimulationDiverged(
            f"{len(paper.diverged)} run(s) diverged: {names}", time=paper.diverged[0].diverged_at
        )
    return 0
