"""workflow/rules/dag/generative.py, the generative family: generate_grasps' inputs and params depend on the
candidate source, the evaluation reads the test shards of GM and of the random baseline, and the targets follow the
config."""

import copy
from types import SimpleNamespace

from pipeline.config import validate_config
from tests.conftest import rule, workflow_dag

dag = workflow_dag()


RULES = SimpleNamespace(
    sample_scenes=rule(table="r/scenes/{split}/{shard}.parquet"),
    render_views=rule(table="r/views/{split}/{shard}.parquet"),
    demonstrate=rule(demos="r/demos.parquet", views="r/demo_views.parquet", figure="r/demos.png"),
    learn_generative=rule(models="r/gm/models", summary="r/gm/summary.parquet"),
    generate_grasps=rule(table="r/candidates/{split}/{shard}.parquet"),
    rollout=rule(table="r/rollouts/{split}/{shard}.parquet", mcap="r/rollouts/{split}/{shard}.mcap"),
    generate_baseline=rule(table="r/baseline/candidates/{split}/{shard}.parquet"),
    rollout_baseline=rule(table="r/baseline/rollouts/{split}/{shard}.parquet", mcap="r/baseline/{split}/{shard}.mcap"),
    evaluate_generative=rule(table="r/evaluation/generative.parquet"),
)


def config(source="gm", baseline=True):
    return validate_config({"sim": {"candidate_source": source}, "grasping": {"baseline": baseline}})


def test_generate_inputs_and_params_follow_the_source():
    gm, rnd = config("gm"), config("random")
    assert dag.candidate_inputs(gm, RULES)["models"] == "r/gm/models"
    assert set(dag.candidate_inputs(rnd, RULES)) == {"scenes", "views"}
    assert dag.candidate_params(rnd) == {} and dag.candidate_params(gm)["n_seeds"] == gm["grasping"]["gm"]["n_seeds"]
    c2 = copy.deepcopy(rnd)
    c2["grasping"]["gm"]["n_seeds"] += 1  # a GM setting does not rerun random candidates
    assert dag.candidate_params(c2) == dag.candidate_params(rnd)


def test_evaluation_reads_the_test_shards_of_both_sources():
    c = config()
    ins = dag.evaluate_generative_inputs(c, RULES)
    n = c["sim"]["shards"]["test"]
    assert set(ins) == {"gm_candidates", "gm_rollouts", "random_candidates", "random_rollouts"}
    assert ins["random_rollouts"] == [f"r/baseline/rollouts/test/{s}.parquet" for s in range(n)]
    assert set(dag.evaluate_generative_inputs(config(baseline=False), RULES)) == {"gm_candidates", "gm_rollouts"}


def test_grasping_targets():
    t = dag.generative_targets(config(), RULES)
    assert "r/demos.png" in t and "r/gm/models" in t and "r/evaluation/generative.parquet" in t
    assert "r/baseline/rollouts/test/0.parquet" in t and not any("train" in f for f in t)
    assert "r/evaluation/generative.parquet" not in dag.generative_targets(config("random"), RULES)
    assert not any("baseline" in f for f in dag.generative_targets(config(baseline=False), RULES))


def test_grasping_params_are_the_keys_the_scripts_read():
    c = config()
    assert set(dag.grasping_params(c, "demonstrate")) == {"demonstrate", "demo_backend"}
    assert dag.grasping_params(c, "learn_generative") == c["grasping"]["gm"]
    assert set(dag.grasping_sim_params(c, "demonstrate")) == {"physics", "executor", "camera", "noise"}
