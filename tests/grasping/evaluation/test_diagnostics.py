"""pipeline.grasping.evaluation.diagnostics: known answers on a tiny table, and the stage in the default DAG."""

import numpy as np
import pandas as pd
import pytest
from sklearn.metrics import roc_auc_score

from pipeline.grasping.evaluation import diagnostics as D
from tests.conftest import run_snakemake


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


def test_ranking_diagnostics_is_in_the_default_dag(tmp_path):
    out = run_snakemake("-n", "--quiet", "rules", "all", cwd=tmp_path).stdout
    assert "ranking_diagnostics" in out
