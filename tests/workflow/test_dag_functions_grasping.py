"""workflow/rules/dag/generative.py, the generative family: generate_grasps' inputs and params depend on the
candidate source, the evaluation reads the test shards of GM and of the random baseline, and the targets follow the
config."""

import ast
import copy
import dataclasses
from types import SimpleNamespace

from pipeline.config import validate_config
from pipeline.grasping.generative import generation, objective, stages, transfer
from pipeline.grasping.generative import model as G
from tests.conftest import ROOT, rule, workflow_dag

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
    failure_table=rule(table="r/failures/failures.parquet"),
    demo_check=rule(table="r/demo_check/demo_check.parquet"),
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
    assert dag.candidate_sim_params(rnd) == dag.sim_params(rnd, "generate_grasps")  # generate_baseline's too
    assert set(dag.sim_params(gm, "generate_grasps")) - set(dag.candidate_sim_params(gm)) == {"random"}
    c2 = copy.deepcopy(gm)
    c2["sim"]["random"]["direction_noise"] *= 2  # nor a setting of the random source GM candidates
    assert dag.candidate_sim_params(c2) == dag.candidate_sim_params(gm)


def test_evaluation_reads_the_test_shards_of_both_sources():
    c = config()
    ins = dag.evaluate_generative_inputs(c, RULES)
    n = c["sim"]["shards"]["test"]
    assert set(ins) == {"gm_candidates", "gm_rollouts", "random_candidates", "random_rollouts"}
    assert ins["random_rollouts"] == [f"r/baseline/rollouts/test/{s}.parquet" for s in range(n)]
    assert set(dag.evaluate_generative_inputs(config(baseline=False), RULES)) == {"gm_candidates", "gm_rollouts"}
    fails = dag.failure_inputs(c, RULES)
    assert set(fails) == {"gm_rollouts", "random_rollouts"} and fails["random_rollouts"] == ins["random_rollouts"]


def test_grasping_targets():
    t = dag.generative_targets(config(), RULES)
    assert "r/demos.png" in t and "r/gm/models" in t and "r/evaluation/generative.parquet" in t
    assert "r/baseline/rollouts/test/0.parquet" in t and not any("train" in f for f in t)
    assert "r/evaluation/generative.parquet" not in dag.generative_targets(config("random"), RULES)
    assert not any("baseline" in f for f in dag.generative_targets(config(baseline=False), RULES))
    assert "r/failures/failures.parquet" in t and "r/demo_check/demo_check.parquet" in t
    rnd = dag.generative_targets(config("random"), RULES)
    assert "r/failures/failures.parquet" not in rnd and "r/demo_check/demo_check.parquet" in rnd


def test_grasping_params_are_the_keys_the_scripts_read():
    c = config()
    assert set(dag.grasping_params(c, "demonstrate")) == {"demonstrate", "demo_backend"}
    assert set(dag.grasping_sim_params(c, "demonstrate")) == {"physics", "executor", "camera", "noise"}
    assert set(dag.grasping_params(c, "demo_check")) == {"demo_check"}
    assert set(dag.grasping_sim_params(c, "demo_check")) == {"physics", "executor"}


def gm_fields_read(module, functions=None):
    """The GMParams fields read as attributes (`params.n_seeds`, `self.p.threads`) in `module`'s source: in the
    named top-level functions, or anywhere in it."""
    names = {f.name for f in dataclasses.fields(G.GMParams)}
    tree = ast.parse((ROOT / module.__name__.replace(".", "/")).with_suffix(".py").read_text())
    roots = [n for n in tree.body if isinstance(n, ast.FunctionDef) and n.name in functions] if functions else [tree]
    assert not functions or len(roots) == len(functions), functions
    return {n.attr for r in roots for n in ast.walk(r) if isinstance(n, ast.Attribute) and n.attr in names}


def test_gm_params_are_the_fields_each_gm_stage_reads():
    """learn_generative's and generate_grasps' `gm` param hold exactly the GMParams fields their code reads: a
    field left out would silently take its dataclass default instead of the config's value."""
    learn = gm_fields_read(G, ["learn_contacts", "learn_config", "learn_model"])
    learn |= gm_fields_read(stages, ["learn_models"])
    generate = gm_fields_read(generation) | gm_fields_read(transfer) | gm_fields_read(objective)
    generate |= gm_fields_read(stages, ["generate_gm"])
    assert set(dag.GM_LEARN_KEYS) == learn and set(dag.GM_GENERATE_KEYS) == generate
    assert learn | generate == {f.name for f in dataclasses.fields(G.GMParams)}  # every GM setting reaches a stage
    c = config()
    full = G.GMParams.from_config(c["grasping"]["gm"])
    for name, keys in dag.GM_KEYS.items():
        gm = dag.gm_params(c, name)
        assert gm == {k: c["grasping"]["gm"][k] for k in keys}, name  # the config's values
        part = G.GMParams.from_config(gm)
        assert all(getattr(part, k) == getattr(full, k) for k in keys), name  # the stage sees what it saw before
    assert dag.gm_params(c, "paired_trial") == dag.candidate_params(c)  # the trial generates as generate_grasps does
    c2 = copy.deepcopy(c)
    c2["grasping"]["gm"]["n_seeds"] += 1  # a generation setting does not rerun the learning
    assert dag.gm_params(c2, "learn_generative") == dag.gm_params(c, "learn_generative")
    c2 = copy.deepcopy(c)
    c2["grasping"]["gm"]["contact_delta"] *= 2  # nor a learning setting the generation
    assert dag.candidate_params(c2) == dag.candidate_params(c)


def test_demonstrate_gets_the_sim_keys_its_script_reads():
    """physics and noise whole, the executor's Timing fields (not chunk), the camera's intrinsics and normals."""
    from pipeline.sim.camera import Intrinsics
    from pipeline.sim.rollout import Timing

    c = config()
    sim = dag.grasping_sim_params(c, "demonstrate")
    assert sim["physics"] == c["sim"]["physics"] and sim["noise"] == c["sim"]["noise"]
    assert (
        set(sim["executor"])
        == {f.name for f in dataclasses.fields(Timing)}
        == set(c["sim"]["executor"]) - {"chunk", "early_exit", "check_s"}
    )
    assert Timing.from_config(sim["executor"]) == Timing.from_config(c["sim"]["executor"])
    assert set(sim["camera"]) == {f.name for f in dataclasses.fields(Intrinsics)} | {"normal_neighbours"}
    assert all(sim["camera"][k] == c["sim"]["camera"][k] for k in sim["camera"])


def test_a_trial_shard_reads_only_the_sim_keys_it_gets(tmp_path):
    """A small shard (primitives, the random fallback) with the trial's `sim` param equals one with the whole
    section: the camera keys left out (backend, gl, clouds) are never read."""
    from pipeline.core.seeds import rng_for
    from pipeline.grasping.evaluation import trial as TRIAL
    from pipeline.grasping.evaluation import trial_methods as TM
    from pipeline.sim import catalog as CAT

    c = config()
    sim = dag.trial_sim_params(c)
    assert set(c["sim"]["camera"]) - set(sim["camera"]) == {"backend", "gl", "clouds"}
    catalog = CAT.write_primitive_objects(tmp_path / "prims")
    trial = {**c["trial"], "scenes_per_shard": 2, "candidates_per_scene": 6}
    shards = [
        TRIAL.run_shard(
            catalog, s, trial, 0, lambda *k: rng_for(7, "paired_trial", 0, *k), methods={"random": TM.rank_random}
        )
        for s in (c["sim"], sim)
    ]
    for key, table in shards[0].items():
        assert table.drop(columns="wall_s", errors="ignore").equals(
            shards[1][key].drop(columns="wall_s", errors="ignore")
        ), key
