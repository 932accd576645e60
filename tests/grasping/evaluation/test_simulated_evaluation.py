"""The simulated evaluation (pipeline.grasping.evaluation.simulated; thesis 5.5, Tables 5.3-5.4, Figure 5.12) on a
hand-made test set whose confusion counts, recalls, top-grasp success and rank curve are known."""

import numpy as np
import pandas as pd
import pytest

from pipeline.grasping.evaluation import simulated as SE
from pipeline.reporting import thesis_values as TV

# Two scenes: a (3 grasps), b (2 grasps). GM's rank order: a0 a1 a2, b0 b1 (named by rank below). The candidate
# ids are not in rank order, so a ranking that followed the ids instead of GM's ranks would be seen.
TEST = pd.DataFrame({
    "scene_id": ["a", "a", "a", "b", "b"],
    "candidate_id": [2, 0, 1, 1, 0],
    "class_name": ["can", "can", "can", "mug", "mug"],
    "source": "gm",
    "rank": [0, 1, 2, 0, 1],
    "label": [0, 1, 0, 0, 1],
})  # fmt: skip
# em1 puts the successes first (p = 0.9, 0.8) and calls a2 a success (0.6): one false positive.
PRED = {
    "em1": pd.DataFrame({"scene_id": TEST.scene_id, "candidate_id": TEST.candidate_id,
                         "p_success": [0.2, 0.9, 0.6, 0.1, 0.8]}),
    "em2": pd.DataFrame({"scene_id": TEST.scene_id, "candidate_id": TEST.candidate_id,
                         "p_success": [0.7, 0.3, 0.1, 0.4, 0.45]}),
}  # fmt: skip


def test_confusion_counts_and_recalls():
    c = SE.confusion(TEST.label, PRED["em1"].p_success)
    assert (c["gts_ps"], c["gts_pf"], c["gtf_ps"], c["gtf_pf"]) == (2, 0, 1, 2)
    assert c["recall_success"] == 1.0 and c["recall_failure"] == pytest.approx(2 / 3)
    assert c["accuracy"] == pytest.approx(4 / 5)
    c2 = SE.confusion(TEST.label, PRED["em2"].p_success)
    assert (c2["gts_ps"], c2["gts_pf"], c2["gtf_ps"], c2["gtf_pf"]) == (0, 2, 1, 2)


def test_top_grasp_and_rank_curve():
    out = SE.evaluate(TEST, PRED, thesis=TV.simulated_evaluation())
    top = out["top_grasp"].set_index("method")
    assert (top.loc["gm", "top_successes"], top.loc["gm", "top_scenes"]) == (0, 2)  # a0, b0 both fail
    assert (top.loc["gea1", "top_successes"], top.loc["gea1", "top_scenes"]) == (2, 2)  # a1, b1
    assert top.loc["gea2", "top_successes"] == 1  # a0 (0.7) fails, b1 (0.45 > 0.4) succeeds
    curve = out["rank_curve"].set_index(["method", "rank"])
    assert curve.loc[("gm", 1), "rate"] == 1.0 and curve.loc[("gm", 2), "scenes"] == 1
    assert curve.loc[("gea1", 0), "rate"] == 1.0 and curve.loc[("gea1", 1), "rate"] == 0.0
    lo, hi = top.loc["gea1", ["top_lo", "top_hi"]]
    assert 0 < lo < 1 == pytest.approx(hi)  # Wilson, 2/2
    assert top.loc["gm", "thesis_top"] == pytest.approx(0.696) and top.loc["gea2", "thesis_top"] == 0.9
    pc = out["per_class"].set_index(["method", "class_name"])
    assert pc.loc[("gea1", "mug"), "top_rate"] == 1.0 and pc.loc[("gea1", "Total"), "top_scenes"] == 2


def test_ties_follow_the_gm_order_and_missing_predictions_fail():
    flat = {"em1": PRED["em1"].assign(p_success=0.5)}
    top = SE.evaluate(TEST, flat)["top_grasp"].set_index("method")
    assert top.loc["gea1", "top_successes"] == top.loc["gm", "top_successes"]
    with pytest.raises(ValueError, match="no prediction"):
        SE.rankings(TEST, {"em1": PRED["em1"].iloc[:3]})


def test_random_source_ranked_by_draw_order_on_the_same_scenes():
    rollouts = pd.DataFrame({"scene_id": ["a", "a", "b", "c"], "candidate_id": [0, 1, 0, 0],
                             "outcome": ["dropped", "success", "success", "success"],
                             "counted": True, "table_collision": False})  # fmt: skip
    cands = rollouts[["scene_id", "candidate_id"]].assign(grasp_type="power")
    top = SE.top_grasp(SE.rankings(TEST, {}, (rollouts, cands))).set_index("method")
    # a: candidate 0 dropped (ignored) so candidate 1; b: 0; scene c is not a test dataset scene
    assert (top.loc["random", "top_successes"], top.loc["random", "top_scenes"]) == (2, 2)


def test_thesis_tables_agree_with_their_printed_percentages():
    t = TV.confusion_tables().set_index("method")
    assert round(100 * t.loc["gea1", "recall_success"]) == 85 and round(100 * t.loc["gea1", "recall_failure"]) == 63
    assert round(100 * t.loc["gea2", "recall_success"]) == 83 and round(100 * t.loc["gea2", "recall_failure"]) == 73
    np.testing.assert_allclose(t["accuracy"], t["accuracy_printed"], atol=6e-4)
    for k, n, pct in TV.TOP_GRASP.values():
        assert n == 1561 and abs(100 * k / n - pct) < 1.1  # GEA2: 1389/1561 = 89.0 %, printed 90 %


# ------------------------------------------------------------ workflow/rules/dag/evaluative.py, the evaluative family
def _dag_and_rules():
    from types import SimpleNamespace

    from tests.conftest import rule, workflow_dag

    dag = workflow_dag()

    rules = SimpleNamespace(
        has=lambda name: name in ("make_objects", "collect_decompositions"),
        make_objects=rule(table="r/objects.parquet"),
        collect_decompositions=rule(table="r/decomposition.parquet"),
        sample_scenes=rule(table="r/scenes/{split}/{shard}.parquet"),
        render_views=rule(table="r/views/{split}/{shard}.parquet"),
        generate_grasps=rule(table="r/candidates/{split}/{shard}.parquet"),
        rollout=rule(table="r/rollouts/{split}/{shard}.parquet"),
        generate_baseline=rule(table="r/baseline/candidates/{split}/{shard}.parquet"),
        rollout_baseline=rule(table="r/baseline/rollouts/{split}/{shard}.parquet"),
        build_dataset=rule(grasps="r/dataset/{split}.parquet", views="r/dataset/{split}_views.parquet"),
        pretrain_backbone=rule(weights="r/models/{model}_backbone.pt"),
        train=rule(
            weights="r/models/{model}.pt",
            table="r/models/{model}_log.parquet",
            val_predictions="r/predictions/{model}/val.parquet",
        ),
        predict=rule(table="r/predictions/{model}/{split}.parquet"),
        evaluate_simulation=rule(table="r/evaluation/simulation.parquet"),
        ranking_diagnostics=rule(table="r/evaluation/ranking_diagnostics.parquet"),
    )
    return dag, rules


def test_dag_inputs_follow_the_init_and_the_models():
    from pipeline.config import validate_config

    dag, rules = _dag_and_rules()
    c = validate_config({"evaluative": {"models": ["em2"]}})
    ins = dag.dataset_inputs(c, rules, "test")
    assert ins["catalog"] == "r/objects.parquet" and len(ins["rollouts"]) == c["sim"]["shards"]["test"]
    assert dag.train_inputs(c, rules, "em2")["backbone"] == "r/models/em2_backbone.pt"
    assert "backbone" not in dag.train_inputs(validate_config({"evaluative": {"init": "scratch"}}), rules, "em1")
    with pytest.raises(ValueError, match="imagenet_weights.em1"):
        dag.train_inputs(validate_config({"evaluative": {"init": "imagenet"}}), rules, "em1")
    given = validate_config({"evaluative": {"init": "imagenet", "imagenet_weights": {"em1": "vgg16.pth"}}})
    assert dag.train_inputs(given, rules, "em1")["backbone"] == "vgg16.pth"
    ev = dag.evaluate_simulation_inputs(c, rules)
    assert set(ev) == {"grasps", "pred_em2", "random_rollouts", "random_candidates", "train", "val_em2"}
    targets = dag.evaluative_targets(c, rules)
    assert "r/models/em2.pt" in targets and "r/models/em1.pt" not in targets
    assert "r/evaluation/ranking_diagnostics.parquet" in targets
    assert dag.evaluative_params(c, "build_dataset") == {
        "image_size": 224,
        "val_fraction": 0.1,
        "balance": "weight",
        "score_view": "reference",
        # the object crop reads the render's crop and depth range beside the `evaluative.crop` keys
        "crop": {"mode": "centre", "size_m": 0.18, "render_crop": 460, "depth_range": [0.3, 1.2]},
        "patch": None,  # EM-L's alone: these models have no eml
        "train_views": 1,  # the schema's default: the thesis's one view per grasp
    }
