"""Bad input never ends in a traceback: `check`, `simulate` and `report` on drawn configurations.

Hypothesis draws TOML files (and some byte strings that are not TOML, or not UTF-8) with wrong
types, extreme magnitudes, NaN and ±inf, empty and oversized arrays, unknown keys and sections.
Whatever the draw, a command must end with exit 0, 1 or 2, no traceback, at most 3 lines on
stderr besides progress and per-check FAILED lines, and on exit 2 no output at all: nothing on
stdout, no plot file, no report folder content.

Cost. A configuration that loads runs the real computation (check: the design of every axis
and Γ compiled for the new configuration, 3–10 s; simulate: one short run, 1–3 s), so the
strategies keep most draws invalid or cheap:
- keys whose valid values are expensive (geometry and working range: a new field-model fit of
  tens of seconds; the force-map seed and mismatch; run lengths and step counts of the
  simulation; codegen) only ever get values that validation must refuse;
- every other key gets anything, including valid extremes: where singular matrices and overflows
  hide (probes with such values gave the bounds in `mlrt_design.config` and the infinite lifted
  norm of an unstable sampled loop; their cases are pinned below);
- `report` gets only draws that fail to load (a report run is ~30 s); the benchmark
  `benchmarks/fuzz_cli.py` runs longer searches, and valid reports.
The search is derandomised (the same examples on every run) and runs in this process
(`mlrt_design.cli.main`), with a private cache folder so the drawn configurations' compiled
objects do not pile up in the user's cache.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import math
import os
import re
import shutil
import typing
from pathlib import Path

import numpy as np
import pytest
import tomli_w
from hypothesis import HealthCheck, assume, currently_in_test_context, event, given, settings
from hypothesis import strategies as st

from mlrt_design.cli import main
from mlrt_design.config import Config, load_config
from mlrt_design.errors import MlrtInputError

# -- the configuration's schema ------------------------------------------------------------


def _leaves(cls: type, prefix: tuple[str, ...] = ()) -> list[tuple[tuple[str, ...], typing.Any, typing.Any]]:
    """(path, type hint, default) of every setting of `cls`, nested sections flattened."""
    hints = typing.get_type_hints(cls)
    default = cls()
    out = []
    for f in dataclasses.fields(cls):
        hint = hints[f.name]
        if dataclasses.is_dataclass(hint):
            out.extend(_leaves(hint, (*prefix, f.name)))
        else:
            out.append(((*prefix, f.name), hint, getattr(default, f.name)))
    return out


LEAVES = _leaves(Config)
SECTIONS = [f.name for f in dataclasses.fields(Config)]

#: sections and keys whose valid values cost minutes or fill caches (module docstring)
COSTLY_PREFIXES = (
    ("magnets",),
    ("coils",),
    ("quadrature",),
    ("working_range",),
    ("simulation", "seed"),
    ("simulation", "mismatch"),
    ("simulation", "n_trials"),
    ("simulation", "circle_trials"),
    ("simulation", "rk4_substeps"),
    ("simulation", "noise", "oversampling"),
    ("simulation", "codegen"),
)


def _costly(path: tuple[str, ...]) -> bool:
    return any(path[: len(p)] == p for p in COSTLY_PREFIXES)


CHEAP = [leaf for leaf in LEAVES if not _costly(leaf[0])]
COSTLY = [leaf for leaf in LEAVES if _costly(leaf[0])]

#: the base of every `simulate` and `report` draw: short runs (one 2 s trial, 2 circle trials of
#: 0.4 s) on CasADi's VM, so a drawn configuration compiles nothing
SHORT_RUN = {"simulation": {"n_trials": 1, "circle_trials": 2, "codegen": False}}
#: a report compares trials 2 onwards with the prediction: its shortest run has 2 trials
SHORT_REPORT = {"simulation": {"n_trials": 2, "circle_trials": 2, "codegen": False}}

#: experiments a short run covers: the coupled circle (0.8 s), the foam contact and the complex
#: disturbance (one 2 s trial each)
SHORT_SCENARIOS = ("circle", "track1-polyfoam", "track2-complex")

# -- values ---------------------------------------------------------------------------------
EXTREME_FLOATS = [math.nan, math.inf, -math.inf, 1e308, -1e308, 1e-300, -1e-300, 5e-324, 0.0, -0.0]
WRONG_TYPES = st.one_of(
    st.text(max_size=20),
    st.booleans(),
    st.lists(st.floats(allow_nan=True), max_size=3),
    st.dictionaries(st.sampled_from(["a", "b"]), st.integers(), max_size=2),
)
OVERSIZED = st.sampled_from([[], [1.0] * 10_000, list(range(5000)), "x" * 10_000, [[[[1]]]]])


def _base_type(hint):
    origin = typing.get_origin(hint)
    if origin is typing.Literal:
        return str
    if origin is tuple:
        return tuple
    return hint


def refused_value(hint, default) -> st.SearchStrategy:
    """Values validation must refuse for a setting of type `hint` (whatever its bounds)."""
    kind = _base_type(hint)
    if kind is float:
        return st.one_of(
            st.sampled_from([math.nan, math.inf, -math.inf, 1e308, -1e308, 10**400]),
            st.text(max_size=5),
            st.booleans(),
            OVERSIZED,
        )
    if kind is int:
        return st.one_of(
            st.sampled_from([-1, -(2**63), 1.5, math.nan, 10**30 + 0.5]), st.text(max_size=5), st.booleans()
        )
    if kind is bool:
        return st.one_of(st.sampled_from([0, 1, "true", 1.0, []]), OVERSIZED)
    if kind is str:
        return st.one_of(st.sampled_from(["", "x" * 10_000, "ZOH", 1, []]), st.text(min_size=30, max_size=40))
    if kind is tuple:
        return st.one_of(OVERSIZED, st.sampled_from([[1, -1], [1, 2, 1], [1.0, -1, 1], "abc", 3]))
    raise AssertionError(f"no strategy for {hint!r}")


def plausible_value(hint, default) -> st.SearchStrategy:
    """A value of the right type near or at the edge of what a study might set: the default scaled
    by 0 … 1e6, or ±1e-300 / 5e-324 (mostly valid, so the computation runs)."""
    kind = _base_type(hint)
    if kind is float:
        return st.sampled_from(
            [default * s for s in (0.0, -1.0, 1e-6, 1e-3, 0.5, 2.0, 1e3, 1e6)] + [1e-300, 5e-324]
        )
    if kind is int and not isinstance(default, bool):
        return st.sampled_from(sorted({0, 1, default + 1, 2 * default, max(default - 1, 0)}))
    if kind is bool:
        return st.booleans()
    if typing.get_origin(hint) is typing.Literal:
        return st.sampled_from(typing.get_args(hint))
    return st.just(default)


def any_value(hint, default) -> st.SearchStrategy:
    """Anything for a setting of type `hint`: refused values, extremes, scaled defaults."""
    kind = _base_type(hint)
    near = []
    if kind in (int, float) and not isinstance(default, bool):
        near = [type(default)(default * s) for s in (0, -1, 1e-6, 0.5, 2, 1e6)]
    return st.one_of(
        refused_value(hint, default),
        st.sampled_from(EXTREME_FLOATS + [0, -1, 2**63 - 1, 10**30] + near),
        st.floats(allow_nan=True, allow_infinity=True),
        st.integers(min_value=-(2**64), max_value=2**64),
        WRONG_TYPES,
    )


#: every section and key name the configuration has
KNOWN_NAMES = {name for path, _, _ in LEAVES for name in path}


def _unknown(name: str) -> bool:
    return name not in KNOWN_NAMES


IDENT = st.from_regex(r"[a-z_][a-z0-9_]{0,12}", fullmatch=True)


def _set(doc: dict, path: tuple[str, ...], value) -> None:
    node = doc
    for name in path[:-1]:
        if not isinstance(node.get(name), dict):
            node[name] = {}
        node = node[name]
    node[path[-1]] = value


@st.composite
def configuration(draw, base: dict | None = None, costly: bool = False) -> bytes:
    """A drawn configuration file as bytes (module docstring); `costly`: expensive keys may get
    any value too (the benchmark's long search)."""
    doc: dict = {k: dict(v) for k, v in (base or {}).items()}
    kinds = ["plausible", "plausible", "values", "values", "refused", "unknown", "shape", "bytes"]
    kind = draw(st.sampled_from(kinds))
    if kind == "bytes":
        text = tomli_w.dumps(doc).encode()
        return draw(
            st.one_of(
                # after the base document: random bytes that happen to be valid TOML (b"", b"\n", a
                # comment) must leave the cheap base in place, not fall back to the costly defaults
                st.binary(max_size=64).map(lambda b: text + b),
                st.just(b"\xff\xfe[mass]\n"),  # a UTF-16 byte-order mark
                st.just(b"\xef\xbb\xbf" + text),  # a UTF-8 byte-order mark, which TOML does not allow
                st.just(text + b"[mass]\nmass = 2.5\xe9\n"),  # a Latin-1 byte
                st.just(b"x = " + b"[" * 3000 + b"]" * 3000),
                st.just(b"[mass\nmass = 2.5\n"),
                st.just(b"[mass]\nmass = " + b"9" * 5000 + b"\n"),
            )
        )
    if kind == "plausible":  # one setting of the right type, often valid: the computation runs
        path, hint, default = draw(st.sampled_from(LEAVES if costly else CHEAP))
        _set(doc, path, draw(plausible_value(hint, default)))
    elif kind == "values":  # a few settings at once, valid extremes included
        pool = LEAVES if costly else CHEAP
        for path, hint, default in draw(st.lists(st.sampled_from(pool), min_size=1, max_size=2)):
            _set(doc, path, draw(any_value(hint, default)))
    elif kind == "refused":  # one setting validation must refuse, anywhere
        path, hint, default = draw(st.sampled_from(COSTLY + CHEAP))
        _set(doc, path, draw(refused_value(hint, default)))
    elif kind == "unknown":  # a key or section that does not exist
        name = draw((IDENT | st.text(min_size=1, max_size=30) | st.just("k" * 5000)).filter(_unknown))
        where = draw(st.sampled_from([(), *[(s,) for s in SECTIONS], ("simulation", "noise")]))
        _set(doc, (*where, name), draw(st.integers() | st.floats(allow_nan=True) | st.just({})))
    else:  # a section that is not a table, or an array of tables
        section = draw(st.sampled_from(SECTIONS + ["simulation.noise"]))
        value = draw(st.sampled_from([3, "mass", [], [1.0] * 100, [{"mass": 2.5}], True]))
        _set(doc, tuple(section.split(".")), value)
    return tomli_w.dumps(doc).encode()


# -- running the CLI -------------------------------------------------------------------------
PROGRESS = re.compile(r"^\[[#-]+\] ")


@dataclasses.dataclass
class Outcome:
    code: int
    stdout: str
    stderr: str


def run_cli(argv: list[str]) -> Outcome:
    """`mlrt-design argv` in this process, stdout and stderr captured (SystemExit is an outcome)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse
            code = exc.code if isinstance(exc.code, int) else 2
    return Outcome(int(code), out.getvalue(), err.getvalue())


def assert_clean(outcome: Outcome, command: str, outputs: list[Path]) -> None:
    """The contract of every command on any input (module docstring)."""
    if currently_in_test_context():  # exit-code counts in --hypothesis-show-statistics
        event(f"exit {outcome.code}")
    assert outcome.code in (0, 1, 2), outcome
    assert "Traceback" not in outcome.stderr, outcome.stderr
    lines = [line for line in outcome.stderr.splitlines() if line.strip()]
    noise = [line for line in lines if not PROGRESS.match(line) and "FAILED" not in line]
    assert len(noise) <= 3, outcome.stderr
    assert all(line.startswith(f"mlrt-design {command}") for line in noise), outcome.stderr
    if outcome.code == 2:
        assert len(noise) >= 1, "exit 2 without saying why"
        assert outcome.stdout == "", f"partial output on exit 2: {outcome.stdout[:200]!r}"
        for path in outputs:
            left = [p for p in path.rglob("*")] if path.is_dir() else ([path] if path.exists() else [])
            assert left == [], f"exit 2 left {left[:5]}"
    else:
        assert outcome.stdout.strip(), "no result on stdout"


def loads(content: bytes, path: Path) -> bool:
    """Whether `content` is a configuration that loads (so a command would run on it)."""
    path.write_bytes(content)
    try:
        load_config(path)
    except MlrtInputError:
        return False
    return True


def assert_cheap(content: bytes, folder: Path, base: dict | None = None) -> None:
    """A drawn configuration that loads must not change a costly setting (a strategy error that
    would cost minutes): compare every costly setting with the base's."""
    path = folder / "probe.toml"
    path.write_bytes(content)
    try:
        drawn = load_config(path).to_dict()
    except MlrtInputError:
        return
    reference = Config.from_dict(base or {}).to_dict()
    for prefix in COSTLY_PREFIXES:
        a, b = drawn, reference
        for name in prefix:
            a, b = a[name], b[name]
        assert a == b, f"the strategy drew a valid value of costly {'.'.join(prefix)}: {a!r}"


def run_check(content: bytes, folder: Path) -> Outcome:
    path = folder / "drawn.toml"
    path.write_bytes(content)
    outcome = run_cli(["check", "--config", str(path)])
    assert_clean(outcome, "check", [])
    return outcome


def run_simulate(content: bytes, folder: Path, scenario: str = "circle") -> Outcome:
    path, plot = folder / "drawn.toml", folder / "run.png"
    path.write_bytes(content)
    plot.unlink(missing_ok=True)
    argv = ["simulate", "--controller", "M4", "--scenario", scenario, "--config", str(path)]
    outcome = run_cli([*argv, "--plot", str(plot)])
    assert_clean(outcome, "simulate", [plot])
    return outcome


def run_report(content: bytes, folder: Path) -> Outcome:
    path, out = folder / "drawn.toml", folder / "report"
    path.write_bytes(content)
    shutil.rmtree(out, ignore_errors=True)  # an earlier draw's report is not this draw's output
    # the calibration (minutes) is covered by its own tests; the fuzz is about the configuration
    outcome = run_cli(["report", "--no-calibrated", "--config", str(path), "--out", str(out)])
    assert_clean(outcome, "report", [out])
    if outcome.code != 2:
        assert (out / "stability_report.html").is_file()
    return outcome


# -- fixtures ---------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fuzz")


def linked_cache(private: Path) -> Path:
    """Fill the folder `private` with links to the user's warm cache and return it: used as
    $MLRT_DESIGN_CACHE, the field-model fits are reused and the drawn configurations' compiled
    objects land in `private`, not in the user's cache."""
    from mlrt_design import _codegen

    warm = _codegen.cache_dir()
    if warm.is_dir():
        for entry in warm.iterdir():
            if entry.is_file():
                os.symlink(entry, private / entry.name)
    return private


@pytest.fixture(scope="module", autouse=True)
def private_cache(tmp_path_factory):
    """This module's own cache folder (`linked_cache`)."""
    private = linked_cache(tmp_path_factory.mktemp("cache"))
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("MLRT_DESIGN_CACHE", str(private))
        yield private


def fuzz(max_examples: int) -> settings:
    """The search's settings: reproducible (derandomised, no example database), no deadline (a
    check of a valid draw takes seconds)."""
    return settings(
        max_examples=max_examples,
        deadline=None,
        derandomize=True,
        database=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.filter_too_much],
    )


# -- the properties ---------------------------------------------------------------------------
@fuzz(max_examples=30)
@given(content=configuration())
def test_check_never_ends_in_a_traceback(content, folder):
    assert_cheap(content, folder)
    run_check(content, folder)


@fuzz(max_examples=25)
@given(content=configuration(base=SHORT_RUN), scenario=st.sampled_from(SHORT_SCENARIOS))
def test_simulate_never_ends_in_a_traceback(content, scenario, folder):
    assert_cheap(content, folder, SHORT_RUN)
    run_simulate(content, folder, scenario)


@fuzz(max_examples=25)
@given(content=configuration(base=SHORT_REPORT))
def test_report_refuses_bad_input_without_leaving_files(content, folder):
    assume(not loads(content, folder / "probe.toml"))  # a valid draw is a 30 s report: the benchmark's
    assert run_report(content, folder).code == 2


# -- the cases the property found or a review named ----------------------------------------------
@pytest.mark.parametrize(
    ("text", "key"),
    [
        ("[mass]\nmass = 1e-300\n", "mass.mass"),  # was LinAlgError: Singular matrix
        ("[mass]\nmass = 1e308\n", "mass.mass"),  # was named `gains.kp`
        ("[pid]\nfilter_ratio = 1e308\n", "pid.filter_ratio"),  # was ZeroDivisionError
        ("[observer]\nsigma = 1e308\n", "observer.sigma"),  # was OverflowError
        ("[ilc]\nk_d = -1e308\n", "ilc.k_d"),  # was an overflow warning
        ("[actuation]\ncomputation_delay_samples = 200\n", "actuation.computation_delay_samples"),  # 4 min
        ("[simulation]\nn_trials = 100000000\n", "simulation.n_trials"),  # ran > 120 s
    ],
)
def test_check_names_the_key_the_user_wrote(text, key, folder):
    outcome = run_check(text.encode(), folder)
    assert outcome.code == 2 and f"`{key}` must be" in outcome.stderr


def test_simulate_refuses_1e8_trials_before_allocating(folder):
    """Was `_ArrayMemoryError` (1.46 TiB) with exit 0; the bound on simulation.n_trials refuses
    it before any work."""
    outcome = run_simulate(b"[simulation]\nn_trials = 100000000\n", folder, scenario="track1-none")
    assert outcome.code == 2 and "`simulation.n_trials` must be an integer from 1 to 1000" in outcome.stderr


def test_check_does_not_depend_on_n_trials(folder):
    """The design's predicted learning curve has its own horizon (design.analysis.PREDICTED_TRIALS),
    so the check prints the same with the shortest and the longest allowed run."""
    short = run_check(b"[simulation]\nn_trials = 1\n", folder)
    long = run_check(b"[simulation]\nn_trials = 1000\n", folder)
    assert short.code == long.code == 0
    assert short.stdout == long.stdout


def test_non_utf8_file_exits_2_naming_the_file(folder):
    outcome = run_check(b"\xff\xfe[mass]\n", folder)
    assert outcome.code == 2 and "must be a UTF-8 text file" in outcome.stderr
    assert str(folder / "drawn.toml") in outcome.stderr


def _singular(config):
    np.linalg.solve(np.zeros((2, 2)), np.ones(2))


def _overflow(config):
    return np.float64(1e308) * 10.0  # a RuntimeWarning, which `main` raises


def _too_big(config):
    raise MemoryError("Unable to allocate 1.46 TiB for an array with shape (24000000000, 8)")


@pytest.mark.parametrize(
    ("failure", "expected"),
    [
        (_singular, "LinAlgError in mlrt_design.design.checks: Singular matrix (a value of [pid]"),
        (_overflow, "RuntimeWarning in mlrt_design.design.checks: overflow encountered"),
        (_too_big, "needs more memory than this machine has; MemoryError"),
    ],
)
def test_numerical_failure_after_validation_is_one_line(folder, monkeypatch, failure, expected):
    """The last resort for what validation cannot see: a numerical error inside the computation of
    a valid configuration ends as one line naming where it failed and the sections that code
    reads, exit 2 (here injected in place of the design of the axes)."""
    import mlrt_design.design.checks as checks

    monkeypatch.setattr(checks, "design_all_axes", failure)
    outcome = run_check(b"", folder)
    assert outcome.code == 2
    assert expected in outcome.stderr


def test_programming_errors_still_show_their_traceback(folder, monkeypatch):
    """Only numerical failures are mapped to exit 2: a bug (here a TypeError) is not bad input and
    must not be disguised as such."""
    import mlrt_design.design.checks as checks

    def bug(config):
        return len(3)

    monkeypatch.setattr(checks, "design_all_axes", bug)
    with pytest.raises(TypeError):
        main(["check"])


def test_unstable_sampled_loop_is_a_failed_check_not_an_overflow(folder):
    """Found by the search: a 400 Hz crossover at 1 kHz sampling makes the sampled loop unstable;
    its Markov parameters overflowed (RuntimeWarning in the lifted ILC map). The lifted norm is
    now infinite and the check fails: exit 1, the JSON still valid (infinities as null)."""
    import json

    path = folder / "fast.toml"
    path.write_text("[pid]\ncrossover_hz = 400.0\n[observer]\nvelocity_filter_hz = 499.0\n")
    outcome = run_cli(["check", "--json", "--config", str(path)])
    assert_clean(outcome, "check", [])
    assert outcome.code == 1 and "FAILED z.ilc.lifted_norm" in outcome.stderr
    report = json.loads(outcome.stdout)
    assert report["axes"]["z"]["ilc"]["lifted_norm"] is None


def test_report_of_one_trial_is_refused_before_running(folder):
    """Found by the long search (benchmarks/fuzz_cli.py, valid reports): with n_trials = 1 the
    report's learning section had no trial after the first and ended in a ValueError traceback
    after the whole run; the command now refuses it up front."""
    outcome = run_report(b"[simulation]\nn_trials = 1\n", folder)
    assert outcome.code == 2
    assert "`simulation.n_trials` must be an integer >= 2; got 1 (the report compares trials 2 onwards)" in (
        outcome.stderr
    )
