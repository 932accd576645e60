"""pipeline.grasping.evaluation.diagnostics: known answers on a tiny table (the stage in the default DAG: tests/grasping/evaluative/test_network_seeds.py)."""

import numpy as np
import pandas as pd
import pytest
from sklearn.metrics import roc_auc_score

from pipeline.grasping.evaluation import diagnostics as D


def table():
    """Scene a: 2 successes / 2 failures; b: 1 / 2; c: failures only (no AUC, counts for top-1 / oracle)."""
    return pd.DataFrame({
        "scene_id": ["a"] * 4 + ["b"] * 3 + ["c"] * 2,
        "candidate_id": [0, 1, 2, 3, 0, 1, 2, 0, 1],
        "rank": [0, 1, 2, 3, 0, 1, 2, 0, 1],
        "log_likelihood": [9.0, 8, 7, 6, 9, 8, 7, 9, 8],
        "label": [0, 1, 0, 1, 0, 0, 1, 0, 0],
        "class_name": ["mug"] * 4 + ["cup"] * 3 + ["cup"] * 2,
        "grasp_type": ["pinch", "wrap", "pinch", "wrap", "pinch", "pinch", "wrap", "pinch", "wrap"],
        "source": "gm",
    })  # fmt: skip


def test_perfect_ranking_auc_one_and_top1_is_oracle():
    t = table()
    d = D.diagnostics(t, {"perfect": t["label"].to_numpy(float)}, n_boot=200).iloc[0]
    assert d["auc"] == 1.0 and d["auc_lo"] == 1.0 and d["auc_scenes"] == 2
    assert d["top1"] == d["oracle"] == pytest.approx(2 / 3) and d["scenes"] == 3
    assert d["top1_successes"] == 2 and d["top5"] == pytest.approx(2 / 3)


def test_reversed_ranking_auc_zero():
    t = table()
    d = D.diagnostics(t, {"reversed": -t["label"].to_numpy(float)}, n_boot=200).iloc[0]
    assert d["auc"] == 0.0 and d["auc_scenes"] == 2
    assert d["top1"] == 0.0 and d["top5"] == pytest.approx(2 / 3)  # all of a and b fit in the top 5


def test_scene_auc_matches_sklearn_and_skips_one_outcome_scenes():
    t = table()
    s = np.array([0.3, 0.9, 0.3, 0.1, 0.5, 0.5, 0.5, 0.2, 0.1])
    a = D.scene_auc(t["scene_id"].to_numpy(), t["label"].to_numpy(), s).set_index("scene_id")
    for scene in ("a", "b"):
        m = (t["scene_id"] == scene).to_numpy()
        assert a.loc[scene, "auc"] == pytest.approx(roc_auc_score(t["label"][m], s[m]))
    assert np.isnan(a.loc["c", "auc"]) and a.loc["b", "auc"] == 0.5  # ties count one half


def test_ties_follow_gm_order():
    t = table()
    top = D.ranked_by(t, np.zeros(len(t)))
    assert (top[top["position"] == 0]["rank"] == 0).all()


def test_random_is_seeded_and_reproducible():
    t = table()
    s1 = D.scores(t, {}, seed=3)["random"]
    assert np.array_equal(s1, D.scores(t, {}, seed=3)["random"])
    assert not np.array_equal(s1, D.scores(t, {}, seed=4)["random"])


def test_grasp_type_regression_learns_the_base_rate():
    train = pd.DataFrame({"grasp_type": ["wrap"] * 10 + ["pinch"] * 10, "label": [1] * 8 + [0] * 2 + [1] * 2 + [0] * 8})
    s = D.scores(table(), {}, train)["grasp_type"]
    t = table()
    assert (s[t["grasp_type"] == "wrap"] > 0.5).all() and (s[t["grasp_type"] == "pinch"] < 0.5).all()


def test_predictions_are_joined_by_key_and_breakdown_groups():
    t = table()
    pred = t[["scene_id", "candidate_id"]].assign(p_success=t["label"].to_numpy(float))[::-1]  # shuffled order
    s = D.scores(t, {"em1": pred})
    assert np.array_equal(s["gea1"], t["label"].to_numpy(float))
    b = D.auc_breakdown(t, {"gea1": s["gea1"]}, n_boot=50)
    assert set(b["by"]) == {"class_name", "grasp_type"}
    assert b.set_index(["by", "group"]).loc[("class_name", "mug"), "auc"] == 1.0


def test_seed_metrics_and_spread_known_answers():
    """Seed 0 ranks perfectly, seed 1 in reverse, seed 2 perfectly: AUC 1, 0, 1 -> mean 2/3, sd 1/sqrt(3), min 0,
    max 1; top-1 2/3, 0, 2/3; accuracy at 0.5 1, 0, 1."""
    t = table()
    y = t["label"].to_numpy(float)
    pred = lambda p: t[["scene_id", "candidate_id"]].assign(p_success=p)  # noqa: E731
    per = D.seed_metrics(t, {0: {"em1": pred(y)}, 1: {"em1": pred(1 - y)}, 2: {"em1": pred(y)}})
    assert list(per["seed"]) == [0, 1, 2] and set(per["method"]) == {"gea1"}
    assert list(per["auc"]) == [1.0, 0.0, 1.0] and list(per["accuracy"]) == [1.0, 0.0, 1.0]
    assert per["top1"].tolist() == pytest.approx([2 / 3, 0, 2 / 3]) and per["top5"].tolist() == pytest.approx(
        [2 / 3] * 3
    )
    s = D.seed_spread(per).iloc[0]
    assert s["seeds"] == 3 and s["auc_mean"] == pytest.approx(2 / 3) and s["auc_sd"] == pytest.approx(3**-0.5)
    assert (s["auc_min"], s["auc_max"]) == (0.0, 1.0) and s["top1_mean"] == pytest.approx(4 / 9)
    one = D.seed_spread(per[per["seed"] == 0].assign(split="val"), by=("split", "method")).iloc[0]
    assert one["split"] == "val" and one["seeds"] == 1 and np.isnan(one["auc_sd"]) and one["auc_min"] == 1.0
    md = D.seed_markdown(D.seed_spread(per))
    assert md.iloc[0, 0] == "EM1 (GEA1)" and md.iloc[0, 2].startswith("0.667 (0.000-1.000), sd 0.577")
    gap = D.seed_spread(per.assign(auc=[1.0, np.nan, 1.0])).iloc[0]  # a seed without an AUC: no mean of the others
    assert gap["seeds"] == 3 and np.isnan(gap["auc_mean"]) and np.isnan(gap["auc_max"]) and gap["top1_max"] > 0


def test_the_first_seed_row_is_the_diagnostics_row():
    """seed_metrics of one seed gives the diagnostics table's AUC, top-1 and top-5 for that network."""
    t = table()
    s = np.array([0.3, 0.9, 0.3, 0.1, 0.5, 0.4, 0.45, 0.2, 0.1])  # b's success second: top-1 1/3, top-2 2/3
    d = D.diagnostics(t, {"gea1": s}, n_boot=20).iloc[0]
    m = D.seed_metrics(t, {0: {"em1": t[["scene_id", "candidate_id"]].assign(p_success=s)}}).iloc[0]
    assert [m["auc"], m["top1"], m["top5"]] == [d["auc"], d["top1"], d["top5"]] and d["top1"] == pytest.approx(1 / 3)
