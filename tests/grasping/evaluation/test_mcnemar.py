"""McNemar on the paired trial (thesis 5.6, Table 5.5): known answers, symmetry, power."""

import numpy as np
import pandas as pd
import pytest

from pipeline.grasping.evaluation import mcnemar as MC
from pipeline.reporting import thesis_values as TV


@pytest.mark.parametrize(
    ("pair", "p_cc", "p_exact"),
    [(("gea1", "gm"), 0.0442, 0.0414), (("gea2", "gm"), 0.0665, 0.0636)],
)
def test_table_5_5_known_answers(pair, p_cc, p_exact):
    res = MC.test(np.array(TV.TABLE_5_5[pair]))
    assert res["p_chi2_cc"] == pytest.approx(p_cc, abs=5e-5)
    assert res["p_exact"] == pytest.approx(p_exact, abs=5e-5)
    assert res["p_chi2_cc"] == pytest.approx(TV.TABLE_5_5_P[pair], abs=5e-5)


def test_table_5_5_rates_reproduce_the_printed_percentages():
    for (first, second), t in TV.TABLE_5_5.items():
        t = np.array(t)
        assert t.sum() == TV.TABLE_5_5_SCENES
        assert t[0].sum() / t.sum() == pytest.approx(TV.TABLE_5_5_RATES[first], abs=5e-4)
        assert t[:, 0].sum() / t.sum() == pytest.approx(TV.TABLE_5_5_RATES[second], abs=5e-4)


def test_table_2x2_and_swap_symmetry():
    rng = np.random.default_rng(0)
    a, b = rng.random(60) < 0.7, rng.random(60) < 0.5
    t = MC.table_2x2(a, b)
    assert t.sum() == 60 and t[0, 0] == np.sum(a & b) and t[0, 1] == np.sum(a & ~b)
    swapped = MC.table_2x2(b, a)
    assert np.array_equal(swapped, t.T)
    r1, r2 = MC.test(t), MC.test(swapped)
    assert r1["p_chi2_cc"] == pytest.approx(r2["p_chi2_cc"]) and r1["p_exact"] == pytest.approx(r2["p_exact"])


@pytest.mark.parametrize("b", [0, 1, 7, 30])
def test_equal_discordance_gives_p_one(b):
    res = MC.test(np.array([[10, b], [b, 4]]))
    assert res["p_chi2_cc"] == pytest.approx(1.0) and res["p_exact"] == pytest.approx(1.0)


def test_exact_and_chi_square_agree_for_large_discordance():
    res = MC.test(np.array([[100, 560], [440, 100]]))
    assert res["p_exact"] == pytest.approx(res["p_chi2_cc"], rel=0.05)
    assert res["p_chi2_cc"] < 0.001


def test_power_formula_pins_the_thesis_effect():
    """Connor's formula gives 75 pairs for Table 5.5's GEA1-GM effect; the corrected test, being conservative,
    needs 82 by its exact power (81 fall short)."""
    assert MC.scenes_for_power(*TV.TABLE_5_5_EFFECT) == 75
    assert MC.power(81, *TV.TABLE_5_5_EFFECT) < 0.8 <= MC.power(82, *TV.TABLE_5_5_EFFECT)
    assert MC.power(49, *TV.TABLE_5_5_EFFECT) == pytest.approx(0.529, abs=5e-4)  # the thesis's 49 scenes
    assert MC.power(200, 0.1, 0.1) < 0.05  # no effect: at most alpha (the corrected test is conservative)


@pytest.mark.parametrize(("n", "p10", "p01"), [(82, *TV.TABLE_5_5_EFFECT), (49, *TV.TABLE_5_5_EFFECT), (120, 0.1, 0.1)])
def test_power_is_the_rejection_rate_of_the_test_itself(n, p10, p01):
    """`power` against a seeded Monte Carlo of paired trials, each judged by `MC.test` (the function the trial
    reports): within 3.5 standard errors of 4,000 draws."""
    rng = np.random.default_rng(7)
    draws = 4000
    u = rng.random((draws, n))
    b, c = (u < p10).sum(1), ((u >= p10) & (u < p10 + p01)).sum(1)
    rejected = np.mean([MC.test(np.array([[n - bi - ci, bi], [ci, 0]]))["p_chi2_cc"] < 0.05 for bi, ci in zip(b, c)])
    expected = MC.power(n, p10, p01)
    assert abs(rejected - expected) < 3.5 * np.sqrt(max(expected * (1 - expected), 0.01) / draws), (rejected, expected)


def test_compare_reproduces_table_5_5_from_outcomes():
    t = np.array(TV.TABLE_5_5[("gea1", "gm")])
    gea1 = [True] * (t[0, 0] + t[0, 1]) + [False] * (t[1, 0] + t[1, 1])
    gm = [True] * t[0, 0] + [False] * t[0, 1] + [True] * t[1, 0] + [False] * t[1, 1]
    out = MC.compare(
        pd.DataFrame({"gea1": gea1, "gm": gm}),
        [("gea1", "gm"), ("gea2", "gm")],
        TV.TABLE_5_5_EFFECT,
        thesis=TV.TABLE_5_5,
        thesis_p=TV.TABLE_5_5_P,
    )
    assert len(out) == 1  # gea2 absent: its pair is skipped
    r = out.iloc[0]
    assert (r["first_only"], r["second_only"]) == (15, 5)
    assert r["p_chi2_cc"] == pytest.approx(0.0442, abs=5e-5) and r["thesis_p"] == 0.0442
    assert r["first_rate"] == pytest.approx(0.776, abs=5e-4) and not r["has_power_80"]
    md = MC.markdown(out)
    assert "| # succs | 23 | 15 |" in md and "p = 0.0442" in md


def test_exact_power_sizing_searches_up_from_connor():
    assert MC.scenes_for_exact_power(*TV.TABLE_5_5_EFFECT) == 82
    assert MC.scenes_for_exact_power(0.3, 0.1, target=0.9) > MC.scenes_for_power(0.3, 0.1, power=0.9)
