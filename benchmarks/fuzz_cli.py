"""The long run of the property-based CLI test (tests/test_cli_fuzz.py): more examples, valid reports.

The suite's run draws 30 configurations for `check` and 25 for `simulate` and `report`, with the
same examples every time, and never lets a costly setting (geometry, working range, run lengths)
take a valid value, nor a report run to completion. This script searches further: a random seed
per run (or --seed), --examples per command, valid reports (`--valid-reports`), and with
`--costly` any setting may take any value (field-model fits and long runs included: slow).

Per command it prints how many draws ended with each exit code, the median time of a refused
draw (exit 2) and of one that ran (exit 0 or 1), and stops at the first draw that breaks the contract (the shrunk example and its outcome).

Run: python benchmarks/fuzz_cli.py [--examples 200] [--commands check simulate report]
     [--seed N] [--costly] [--valid-reports]
"""

from __future__ import annotations

import argparse
import collections
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MPLBACKEND", "Agg")
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

import test_cli_fuzz as fuzz  # noqa: E402
from hypothesis import HealthCheck, Phase, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


def search(command: str, examples: int, seed: int | None, costly: bool, valid_reports: bool) -> None:
    """Draw `examples` configurations for `command` and check the contract on each."""
    with tempfile.TemporaryDirectory(prefix=f"fuzz-{command}-") as tmp:
        _search(command, Path(tmp), examples, seed, costly, valid_reports)


def _search(command: str, folder: Path, examples: int, seed: int | None, costly: bool, valid_reports: bool):
    counts: collections.Counter[int] = collections.Counter()
    times: dict[bool, list[float]] = {False: [], True: []}  # refused (exit 2) / ran (exit 0, 1)
    base = {"check": None, "simulate": fuzz.SHORT_RUN, "report": fuzz.SHORT_REPORT}[command]

    @settings(
        max_examples=examples,
        deadline=None,
        database=None,
        suppress_health_check=list(HealthCheck),
        # a valid report takes ~30 s: shrinking a failing one would take hours, report it as drawn
        phases=[Phase.explicit, Phase.generate] if command == "report" else list(Phase),
    )
    @given(
        content=fuzz.configuration(base=base, costly=costly), scenario=st.sampled_from(fuzz.SHORT_SCENARIOS)
    )
    def draw(content, scenario):
        if command == "report" and not valid_reports and fuzz.loads(content, folder / "probe.toml"):
            return  # a valid draw is a whole report (~30 s)
        t0 = time.perf_counter()
        if command == "simulate":
            outcome = fuzz.run_simulate(content, folder, scenario)
        else:
            outcome = {"check": fuzz.run_check, "report": fuzz.run_report}[command](content, folder)
        times[outcome.code != 2].append(time.perf_counter() - t0)
        counts[outcome.code] += 1

    if seed is not None:
        from hypothesis import seed as with_seed

        draw = with_seed(seed)(draw)
    t0 = time.perf_counter()
    draw()
    wall = time.perf_counter() - t0
    exits = ", ".join(f"exit {code}: {n}" for code, n in sorted(counts.items()))
    refused, ran = (statistics.median(times[k]) if times[k] else float("nan") for k in (False, True))
    print(
        f"{command:<9} {sum(counts.values()):4d} draws ({exits}); median {refused:.3f} s refused, "
        f"{ran:.2f} s run; {wall:.0f} s in all"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--examples", type=int, default=200, help="draws per command (default 200)")
    parser.add_argument("--commands", nargs="+", default=["check", "simulate", "report"])
    parser.add_argument("--seed", type=int, default=None, help="seed of the search (default: random)")
    parser.add_argument("--costly", action="store_true", help="let costly settings take valid values too")
    parser.add_argument("--valid-reports", action="store_true", help="run the report on valid draws too")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="fuzz-cache-") as cache:
        os.environ["MLRT_DESIGN_CACHE"] = str(fuzz.linked_cache(Path(cache)))
        for command in args.commands:
            search(command, args.examples, args.seed, args.costly, args.valid_reports)


if __name__ == "__main__":
    main()
