"""Summaries of a finished study, computed column by column from its files.

- the yield: the fraction of samples passing every check, with a binomial confidence interval
  (Wilson score or Clopper–Pearson, from `scipy.stats.binomtest(...).proportion_ci`);
- quantiles of every metric, and the worst samples with the index that reproduces each;
- a sensitivity ranking: Spearman's rank correlation of every sampled quantity with each failing
  check's margin (or its pass/fail), `scipy.stats.spearmanr`.

A function given a `StudyStore` reads only the columns it needs, one at a time; a caller that asks
for many summaries passes `StudyStore.summary_rows()`, which reads the study's files once when they
fit in memory.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

from mlrt_design._validate import fail, in_range, one_of, positive_int
from mlrt_design.study.store import LoadedRows, StudyStore, write_json_atomically

__all__ = [
    "QUANTILES",
    "YieldEstimate",
    "all_pass",
    "quantiles",
    "sensitivity",
    "summarize",
    "worst_samples",
    "write_summary",
    "yield_estimate",
]

#: the quantiles reported for every metric
QUANTILES = (0.0, 0.01, 0.05, 0.25, 0.5, 0.75, 0.95, 0.99, 1.0)

_CI_METHODS = {"wilson": "wilson", "clopper-pearson": "exact"}


@dataclass(frozen=True)
class YieldEstimate:
    """Samples passing every check: `passed` of `n`, the fraction and its confidence interval."""

    passed: int
    n: int
    fraction: float
    low: float
    high: float
    confidence: float
    method: str

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def yield_estimate(passed: int, n: int, *, confidence: float = 0.95, method: str = "wilson") -> YieldEstimate:
    """The yield `passed / n` with a two-sided binomial confidence interval.

    Parameters
    ----------
    passed, n : int
        Samples passing every check, and samples in all (n ≥ 1, 0 ≤ passed ≤ n).
    confidence : float
        Confidence level of the interval, in (0, 1).
    method : {"wilson", "clopper-pearson"}
        Wilson's score interval (close to nominal coverage, good for yields near 1), or the
        Clopper–Pearson "exact" interval (coverage at least nominal, wider).

    Returns
    -------
    YieldEstimate

    References
    ----------
    .. [1] E. B. Wilson, "Probable inference, the law of succession, and statistical
       inference", J. Am. Stat. Assoc. 22 (1927) 209–212.
    .. [2] C. J. Clopper, E. S. Pearson, "The use of confidence or fiducial limits illustrated
       in the case of the binomial", Biometrika 26 (1934) 404–413.
    .. [3] `scipy.stats.binomtest`, ``BinomTestResult.proportion_ci``.
    """
    positive_int("n", n)
    if isinstance(passed, bool) or not isinstance(passed, (int, np.integer)) or not 0 <= passed <= n:
        fail("passed", f"an integer in [0, {n}]", passed)
    in_range("confidence", confidence, 0.0, 1.0, closed=False)
    one_of("method", method, tuple(_CI_METHODS))
    ci = stats.binomtest(int(passed), n).proportion_ci(
        confidence_level=confidence, method=_CI_METHODS[method]
    )
    return YieldEstimate(int(passed), n, passed / n, float(ci.low), float(ci.high), confidence, method)


def _store(store: StudyStore | str | Path) -> StudyStore:
    return store if isinstance(store, StudyStore) else StudyStore(store)


def _columns_exist(store: StudyStore, names: Sequence[str]) -> None:
    known = store.column_names()
    for name in names:
        if name not in known:
            fail("column", "one of the study's columns (" + ", ".join(known) + ")", name)


def all_pass(store: StudyStore | str | Path, checks: Sequence[str]) -> np.ndarray:
    """Per sample (in index order): True when every boolean column in `checks` is True."""
    store = _store(store)
    _columns_exist(store, checks)
    parts = []
    for table in store.iter_tables(checks):
        ok = np.ones(table.num_rows, dtype=bool)
        for name in checks:
            # a missing verdict (null) is not a pass
            ok &= table.column(name).fill_null(False).to_numpy(zero_copy_only=False).astype(bool)
        parts.append(ok)
    return np.concatenate(parts) if parts else np.zeros(0, dtype=bool)


def _finite(values: np.ndarray) -> np.ndarray:
    values = np.asarray(values, dtype=float)
    return values[np.isfinite(values)]


def quantiles(
    store: StudyStore | str | Path, columns: Sequence[str], q: Sequence[float] = QUANTILES
) -> dict[str, dict[str, Any]]:
    """For each column: ``{"n": finite values, "non_finite": count, "quantiles": {"0.05": …}}``.

    Quantiles are NumPy's default (linear interpolation between order statistics) over the
    finite values; None where a column has none.
    """
    store = _store(store)
    _columns_exist(store, columns)
    result = {}
    for name in columns:
        raw = np.asarray(store.column(name), dtype=float)
        values = _finite(raw)
        qs = np.quantile(values, q) if values.size else [math.nan] * len(q)
        result[name] = {
            "n": int(values.size),
            "non_finite": int(raw.size - values.size),
            "quantiles": {f"{p:g}": _json_float(v) for p, v in zip(q, qs, strict=True)},
        }
    return result


def worst_samples(
    store: StudyStore | str | Path, column: str, *, k: int = 5, lowest: bool = True
) -> list[dict[str, Any]]:
    """The `k` samples with the lowest (or highest) finite `column`, as ``{"index", "value"}``.

    Ties are broken by the smaller index, so the list is the same for any run of the study.
    """
    store = _store(store)
    _columns_exist(store, [column])
    positive_int("k", k)
    table = store.read_table([column])
    index = table.column("index").to_numpy()
    values = np.asarray(table.column(column).to_numpy(zero_copy_only=False), dtype=float)
    keep = np.isfinite(values)
    index, values = index[keep], values[keep]
    order = np.lexsort((index, values if lowest else -values))[:k]
    return [{"index": int(index[i]), "value": float(values[i])} for i in order]


def sensitivity(
    store: StudyStore | str | Path, inputs: Sequence[str], targets: Sequence[str]
) -> dict[str, list[dict[str, Any]]]:
    """Spearman's ρ of every input column with every target column, ranked by |ρ|.

    Returns ``{target: [{"input", "rho", "pvalue", "n"}, …]}``, strongest first; pairs are taken
    where both values are finite, and an input (or target) that is constant there gets ρ = None
    (ranked last) instead of SciPy's warning. Booleans (pass/fail) count as 0/1.
    """
    store = _store(store)
    _columns_exist(store, [*inputs, *targets])
    columns = {name: np.asarray(store.column(name), dtype=float) for name in {*inputs, *targets}}
    ranking = {}
    for target in targets:
        y_all = columns[target]
        rows = []
        for name in inputs:
            x_all = columns[name]
            keep = np.isfinite(x_all) & np.isfinite(y_all)
            x, y = x_all[keep], y_all[keep]
            if x.size < 3 or np.ptp(x) == 0 or np.ptp(y) == 0:
                rows.append({"input": name, "rho": None, "pvalue": None, "n": int(x.size)})
                continue
            res = stats.spearmanr(x, y)
            rows.append(
                {"input": name, "rho": float(res.statistic), "pvalue": float(res.pvalue), "n": int(x.size)}
            )
        rows.sort(key=lambda r: (r["rho"] is None, -abs(r["rho"] or 0.0), r["input"]))
        ranking[target] = rows
    return ranking


def _json_float(value: float) -> float | None:
    value = float(value)
    return value if math.isfinite(value) else None


def summarize(
    store: StudyStore | str | Path,
    *,
    checks: Sequence[str],
    metrics: Sequence[str] = (),
    inputs: Sequence[str] = (),
    margins: Mapping[str, str] | None = None,
    lower_is_worse: Mapping[str, bool] | None = None,
    worst: int = 5,
    confidence: float = 0.95,
    method: str = "wilson",
) -> dict[str, Any]:
    """The summary of a study as a JSON-ready dict.

    Parameters
    ----------
    store : StudyStore or path
        The study folder.
    checks : sequence of str
        Boolean pass/fail columns; the yield is the fraction passing all of them.
    metrics : sequence of str
        Numeric columns to give quantiles and worst samples for.
    inputs : sequence of str
        The sampled quantities, ranked by their rank correlation with each failing check.
    margins : mapping, optional
        Check column → its margin column (positive = pass); the ranking then correlates with the
        margin, which carries more than pass/fail. Without one, with the pass/fail itself.
    lower_is_worse : mapping, optional
        Metric → True when a low value is bad (a margin), False when a high one is (an error);
        default True for every metric.
    worst : int
        Worst samples listed per metric.
    confidence, method
        The yield's interval (`yield_estimate`).

    Returns
    -------
    dict
        ``{"samples", "yield", "checks": {name: {"passed", "fraction"}}, "metrics": …,
        "worst": {metric: [{"index", "value"}]}, "sensitivity": {check: [...]}}``.
    """
    store = _store(store)
    if not isinstance(store, LoadedRows):
        store = store.summary_rows()
    margins = dict(margins or {})
    lower_is_worse = dict(lower_is_worse or {})
    ok = all_pass(store, checks)
    n = int(ok.size)
    if n == 0:
        fail("store", "a study folder with at least one written chunk", str(store.root))
    per_check = {}
    failing = []
    for name in checks:
        passed = int(all_pass(store, [name]).sum())
        per_check[name] = {"passed": passed, "fraction": passed / n}
        if passed < n:
            failing.append(name)
    targets = {name: margins.get(name, name) for name in failing}
    ranking = sensitivity(store, list(inputs), sorted(set(targets.values()))) if inputs and targets else {}
    return {
        "samples": n,
        "yield": yield_estimate(int(ok.sum()), n, confidence=confidence, method=method).to_dict(),
        "checks": per_check,
        "metrics": quantiles(store, list(metrics)) if metrics else {},
        "worst": {m: worst_samples(store, m, k=worst, lowest=lower_is_worse.get(m, True)) for m in metrics},
        "sensitivity": {name: {"against": col, "ranking": ranking[col]} for name, col in targets.items()},
    }


def write_summary(store: StudyStore | str | Path, summary: Mapping[str, Any]) -> Path:
    """Write `summary` to summary.json in the study folder, atomically (whole or not at all)."""
    store = _store(store)
    return write_json_atomically(store.summary_path, dict(summary))
