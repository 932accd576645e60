"""McNemar's test on the paired trial (thesis Section 5.6, Table 5.5), its 2 x 2 tables, and the trial's power.

Table 5.5 lays the paired outcomes out as rows = the evaluative method (GEA1 or GEA2: successes, failures), columns
= GM (successes, failures); the discordant cells are b = (row succeeds, GM fails) and c = (row fails, GM succeeds).
The thesis's p-values (0.0442 for b = 15, c = 5; 0.0665 for b = 14, c = 5) are the two-tailed chi-square test with
Edwards' continuity correction, chi2 = (|b - c| - 1)^2 / (b + c), 1 degree of freedom; the exact binomial version
(b ~ Bin(b + c, 1/2), two-tailed) is reported beside it. Both come from statsmodels
(`statsmodels.stats.contingency_tables.mcnemar`), not from hand-written formulas.

Power: the number of pairs a difference needs (`scenes_for_power`) is Connor's (1987) sample-size formula for the
McNemar test, n = (z_{a/2} sqrt(psi) + z_b sqrt(psi - delta^2))^2 / delta^2, with psi = p10 + p01 the share of
discordant pairs and delta = p10 - p01 their difference; the thesis's effect is p10 = 15/49, p01 = 5/49 (about 75
scenes for 80 % power at alpha 0.05). `power` gives the exact power of the continuity-corrected test at a given n
for the same effect (summing over the binomial number of discordant pairs and the binomial split of them), which
checks the formula (tests/grasping/evaluation/test_mcnemar.py); the corrected test is conservative, so its exact power reaches 80 % at
82 scenes (`scenes_for_exact_power`), the number the trial is sized by.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping

import numpy as np
import pandas as pd
from scipy import stats
from statsmodels.stats.contingency_tables import mcnemar as sm_mcnemar

from pipeline.core.stats import wilson


def table_2x2(first: Iterable[bool], second: Iterable[bool]) -> np.ndarray:
    """[[both succeed, first only], [second only, both fail]] from paired outcomes (Table 5.5's layout: `first` is
    the row method, `second` the column method)."""
    a, b = np.asarray(list(first), bool), np.asarray(list(second), bool)
    if a.shape != b.shape:
        raise ValueError("paired outcomes must have the same length")
    return np.array([[np.sum(a & b), np.sum(a & ~b)], [np.sum(~a & b), np.sum(~a & ~b)]], dtype=np.int64)


def test(table: np.ndarray) -> dict[str, float]:
    """Two-tailed McNemar p-values of a 2 x 2 table: `p_chi2_cc` (continuity-corrected chi-square, what the thesis
    reports), `p_exact` (binomial), the statistic; b = c = 0 (no discordant pair) gives p = 1."""
    t = np.asarray(table, dtype=np.int64)
    b, c = int(t[0, 1]), int(t[1, 0])
    if b + c == 0:
        return {"b": 0, "c": 0, "chi2_cc": 0.0, "p_chi2_cc": 1.0, "p_exact": 1.0}
    cc = sm_mcnemar(t, exact=False, correction=True)
    ex = sm_mcnemar(t, exact=True)
    # statsmodels does not truncate the correction: b = c would give (|0| - 1)^2 / (b + c) > 0. A continuity
    # correction never carries a difference past zero (Yates), so b = c is chi2 = 0, p = 1.
    chi2, p = (0.0, 1.0) if b == c else (float(cc.statistic), float(cc.pvalue))
    return {
        "b": b,
        "c": c,
        "chi2_cc": chi2,
        "p_chi2_cc": min(1.0, p),
        "p_exact": min(1.0, float(ex.pvalue)),
    }


def scenes_for_power(p10: float, p01: float, power: float = 0.8, alpha: float = 0.05) -> int:
    """Pairs needed to detect discordant shares p10 vs p01 with the given power (Connor 1987; module docstring)."""
    psi, delta = p10 + p01, abs(p10 - p01)
    if delta == 0:
        return math.inf  # type: ignore[return-value]
    za, zb = stats.norm.ppf(1 - alpha / 2), stats.norm.ppf(power)
    n = (za * math.sqrt(psi) + zb * math.sqrt(max(psi - delta * delta, 0.0))) ** 2 / (delta * delta)
    return int(math.ceil(n))


def power(n: int, p10: float, p01: float, alpha: float = 0.05, exact: bool = False) -> float:
    """Exact power of the two-tailed McNemar test (continuity-corrected chi-square, or exact binomial) at n pairs
    whose discordant shares are p10, p01: sum over D ~ Bin(n, p10 + p01) and b | D ~ Bin(D, p10 / (p10 + p01))."""
    psi = p10 + p01
    if n <= 0 or psi <= 0:
        return 0.0
    d = np.arange(n + 1)
    pd_ = stats.binom.pmf(d, n, psi)
    theta = p10 / psi
    total = 0.0
    for dd, w in zip(d, pd_):
        if dd == 0 or w < 1e-12:
            continue
        b = np.arange(dd + 1)
        if exact:
            p = np.minimum(1.0, 2 * np.minimum(stats.binom.cdf(b, dd, 0.5), stats.binom.sf(b - 1, dd, 0.5)))
        else:
            chi2 = np.maximum(np.abs(2 * b - dd) - 1, 0) ** 2 / dd  # truncated correction, as in `test`
            p = stats.chi2.sf(chi2, 1)
        total += w * float(np.sum(stats.binom.pmf(b, dd, theta)[p < alpha]))
    return total


def scenes_for_exact_power(p10: float, p01: float, target: float = 0.8, alpha: float = 0.05, limit: int = 5000) -> int:
    """The smallest n whose exact power (`power`, continuity-corrected test) reaches `target`, searched upward from
    Connor's n (the corrected test is conservative, so it needs a few more: 82 instead of 75 for Table 5.5)."""
    n = scenes_for_power(p10, p01, target, alpha)
    while n < limit and power(n, p10, p01, alpha) < target:
        n += 1
    return n


def compare(
    outcomes: pd.DataFrame,
    pairs: Iterable[tuple[str, str]],
    effect: tuple[float, float],
    alpha: float = 0.05,
    thesis: Mapping[tuple[str, str], list[list[int]]] | None = None,
    thesis_p: Mapping[tuple[str, str], float] | None = None,
) -> pd.DataFrame:
    """One row per (row method, column method) present in `outcomes` (a wide table: one boolean column of success
    per method, one row per scene): the 2 x 2 cells, both p-values, each method's success rate with its 95 % Wilson
    interval, the thesis's Table 5.5 cells (`thesis`) and p-values (`thesis_p`) where it has the pair, and the
    power at the trial's size to detect `effect`, the discordant shares (p10, p01) the power is planned for."""
    rows = []
    thesis, thesis_p = thesis or {}, thesis_p or {}
    n_connor = scenes_for_power(*effect, 0.8, alpha)
    n_needed = scenes_for_exact_power(*effect, 0.8, alpha)
    for first, second in pairs:
        if first not in outcomes or second not in outcomes:
            continue
        t = table_2x2(outcomes[first], outcomes[second])
        n = int(t.sum())
        res = test(t)
        s1, s2 = int(t[0].sum()), int(t[:, 0].sum())
        lo1, hi1 = wilson(s1, n)
        lo2, hi2 = wilson(s2, n)
        published = thesis.get((first, second))
        rows.append(
            {
                "first": first,
                "second": second,
                "scenes": n,
                "both_succeed": int(t[0, 0]),
                "first_only": int(t[0, 1]),
                "second_only": int(t[1, 0]),
                "both_fail": int(t[1, 1]),
                **{k: res[k] for k in ("chi2_cc", "p_chi2_cc", "p_exact")},
                "first_rate": s1 / n if n else np.nan,
                "first_lo": lo1,
                "first_hi": hi1,
                "second_rate": s2 / n if n else np.nan,
                "second_lo": lo2,
                "second_hi": hi2,
                "significant": bool(res["p_chi2_cc"] < alpha),
                "thesis_b": published[0][1] if published else np.nan,
                "thesis_c": published[1][0] if published else np.nan,
                "thesis_p": thesis_p.get((first, second), np.nan),
                "power_thesis_effect": power(n, *effect, alpha),
                "scenes_needed_connor": n_connor,
                "scenes_needed_80": n_needed,
                "has_power_80": bool(n >= n_needed),
            }
        )
    return pd.DataFrame(rows)


def markdown(table: pd.DataFrame, methods: Mapping[str, str] | None = None) -> str:
    """Table 5.5 layout per pair, then the summary: what `mcnemar.md` holds."""
    name = (lambda m: methods.get(m, m.upper())) if methods else (lambda m: m.upper())
    out = ["# Paired trial: McNemar tests (thesis Section 5.6, Table 5.5)", ""]
    for _, r in table.iterrows():
        f, s = name(r["first"]), name(r["second"])
        out += [
            f"## {f} vs {s} ({int(r['scenes'])} scenes)",
            "",
            f"| {f} \\ {s} | # succs | # fails |",
            "| --- | --- | --- |",
            f"| # succs | {int(r['both_succeed'])} | {int(r['first_only'])} |",
            f"| # fails | {int(r['second_only'])} | {int(r['both_fail'])} |",
            "",
            f"- success {f} {100 * r['first_rate']:.1f} % (95 % Wilson {100 * r['first_lo']:.1f}-"
            f"{100 * r['first_hi']:.1f}), {s} {100 * r['second_rate']:.1f} % ({100 * r['second_lo']:.1f}-"
            f"{100 * r['second_hi']:.1f})",
            f"- McNemar two-tailed: chi-square with continuity correction p = {r['p_chi2_cc']:.4f}, "
            f"exact binomial p = {r['p_exact']:.4f}",
        ]
        if not pd.isna(r["thesis_p"]):
            out.append(
                f"- thesis (Table 5.5): b = {int(r['thesis_b'])}, c = {int(r['thesis_c'])}, p = {r['thesis_p']:.4f}"
            )
        out += [
            f"- power to detect the thesis's effect (p10 = 15/49, p01 = 5/49) at this size: "
            f"{100 * r['power_thesis_effect']:.0f} % (80 % needs {int(r['scenes_needed_80'])} scenes by exact power, {int(r['scenes_needed_connor'])} by "
            "Connor 1987)",
            "",
        ]
    return "\n".join(out)
