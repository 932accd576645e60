"""workflow/rules/dag/ (shapes, chop, chop_eval, objects, sim), the functions the rule files call while Snakemake
builds the DAG: which datasets, which inputs, what `all` builds per family, and the config slice each rule's
`params:` passes."""

import copy
import dataclasses
from types import SimpleNamespace

import pytest
import yaml

from pipeline.chop.layers import Params
from pipeline.config import validate_config
from tests.conftest import ROOT, rule, workflow_dag

dag = workflow_dag()


def config(**chop_eval):
    c = yaml.safe_load((ROOT / "config.yaml").read_text())
    c["chop_eval"] = {**c.get("chop_eval", {}), **chop_eval}
    return validate_config(copy.deepcopy(c))


class Rules(SimpleNamespace):
    """Snakemake's `rules` namespace, as far as the dag package uses it."""

    def has(self, name):
        return hasattr(self, name)


RULES = Rules(
    prepare_shapes=rule(table="r/shapes/{dataset}/images.parquet", sheet="r/shapes/{dataset}/contact_sheet.png"),
    extract_features=rule(table="r/chop/{dataset}/layer1.parquet"),
    mine_layer=rule(
        realisations="r/chop/{dataset}/layer{layer}/realisations.parquet",
        projections="r/chop/{dataset}/layer{layer}/projections.parquet",
        status="r/chop/{dataset}/layer{layer}/status.json",
    ),
    vocabulary=rule(
        parts="r/chop/{dataset}/vocabulary/parts.parquet", modes="r/chop/{dataset}/vocabulary/modes.parquet"
    ),
    vocabulary_pictures=rule(index="r/chop/{dataset}/vocabulary/pictures.md"),
    infer=rule(table="r/{dataset}/inference.parquet"),
    retrieve=rule(table="r/{dataset}/retrieval.parquet"),
    classify=rule(table="r/{dataset}/classification.parquet"),
    classification_tables=rule(table="r/classification_summary.parquet"),
    growth=rule(table="r/growth/{experiment}.parquet"),
    or_ablation=rule(table="r/or_ablation.parquet"),
    inspect_realisations=rule(figure="r/{dataset}/inspection.png"),
    hybrid=rule(view="r/chop/hybrid/hybrid.md", figure="r/chop/hybrid/curves.png"),
    object_silhouettes=rule(
        table="r/shapes/objects/images.parquet",
        large="r/shapes/objects/images_large.parquet",
        sheet="r/shapes/objects/contact_sheet.png",
    ),
    make_objects=rule(table="r/objects/objects.parquet"),
    collect_decompositions=rule(table="r/objects/decomposition.parquet"),
    gallery_objects=rule(png="r/objects/gallery.png", imported="r/objects/gallery_imported.png"),
    gallery_decompositions=rule(png="r/objects/decompositions.png"),
    rollout=rule(table="r/rollouts/{split}/{shard}.parquet", mcap="r/rollouts/{split}/{shard}.mcap"),
    render_views=rule(colourised="r/views/{split}/{shard}_c.png", cameras="r/views/{split}/{shard}_k.png"),
)


def test_use_objects_follows_shapes_datasets_unless_set():
    c = config()
    assert dag.use_objects(c) == ("objects" in c["shapes"]["datasets"])
    assert dag.use_objects(config(use_objects=True)) is True
    assert dag.growth_inputs(config(use_objects=True), RULES) == {
        "animals": "r/shapes/animals/images.parquet",
        "objects": "r/shapes/objects/images.parquet",
    }
    assert list(dag.growth_inputs(config(use_objects=False), RULES)) == ["animals"]


def test_datasets_need_inference_and_a_vocabulary():
    c = config(infer_datasets=["animals", "convex"], classify_datasets=["convex", "mnist_rot", "animals"])
    assert dag.chop_eval_datasets(c, "classify_datasets") == ["convex", "animals"]
    c["chop"]["datasets"] = ["animals"]
    assert dag.chop_eval_datasets(c, "classify_datasets") == ["animals"]
    assert dag.chop_datasets(c) == ["animals"]


def test_chop_eval_targets_expand_per_dataset_and_experiment():
    c = config(infer_datasets=["animals"], retrieve_datasets=["animals"], classify_datasets=["animals"])
    t = dag.chop_eval_targets(c, RULES)
    assert "r/animals/classification.parquet" in t and "r/animals/inspection.png" in t
    assert "r/classification_summary.parquet" in t and "r/or_ablation.parquet" in t
    assert {f"r/growth/{e}.parquet" for e in ("classes", "objects", "views")} <= set(t)
    assert not any("convex" in f for f in t)


def test_hybrid_runs_on_its_datasets_with_a_vocabulary_and_is_a_target():
    c = config(hybrid={"datasets": ["mnist_rot", "animals", "nosuch"]})
    assert dag.hybrid_datasets(c) == ["mnist_rot", "animals"]
    assert dag.hybrid_inputs(c, RULES)["animals_modes"] == "r/chop/animals/vocabulary/modes.parquet"
    assert len(dag.hybrid_inputs(c, RULES)) == 6 and "r/chop/hybrid/curves.png" in dag.chop_eval_targets(c, RULES)
    c["chop"]["datasets"] = ["convex"]
    assert dag.hybrid_datasets(c) == [] and "r/chop/hybrid/hybrid.md" not in dag.chop_eval_targets(c, RULES)


def test_every_family_has_targets_of_one_signature():
    c = config()
    assert dag.shapes_targets(c, RULES)[0] == "r/shapes/animals/images.parquet"
    assert len(dag.shapes_targets(c, RULES)) == 2 * len(c["shapes"]["datasets"])
    assert dag.chop_targets(c, RULES)[: len(dag.chop_datasets(c))] == [
        f"r/chop/{d}/vocabulary/parts.parquet" for d in dag.chop_datasets(c)
    ]
    sim = dag.sim_targets(c, RULES)
    n = sum(c["sim"]["shards"].values())
    assert len(sim) == 2 * n + 2 * 2  # table + MCAP per shard, two pictures for shard 0 of each split
    assert "r/rollouts/test/0.mcap" in sim and "r/views/train/0_c.png" in sim
    for family in ("shapes", "chop", "chop_eval", "objects", "sim"):
        assert getattr(dag, f"{family}_targets")(c, RULES), family


def test_mining_reads_layer1_features_then_the_previous_step():
    wc = SimpleNamespace(dataset="animals", layer="1")
    assert dag.mine_inputs(RULES, wc) == {"layer1": "r/chop/animals/layer1.parquet"}
    wc = SimpleNamespace(dataset="animals", layer="3")
    assert dag.mine_inputs(RULES, wc) == {
        "realisations": "r/chop/animals/layer2/realisations.parquet",
        "projections": "r/chop/animals/layer2/projections.parquet",
        "status": "r/chop/animals/layer2/status.json",
    }


def test_sim_objects_come_from_the_objects_rules_when_present():
    assert dag.sim_object_inputs(RULES) == {
        "catalog": "r/objects/objects.parquet",
        "models": "r/objects/decomposition.parquet",
    }
    assert dag.sim_object_inputs(Rules(rollout=RULES.rollout)) == {}


def test_pick_keeps_only_the_named_keys():
    c = config()
    assert dag.pick(c, "sim", ["threads", "physics.timestep"]) == {
        "threads": c["sim"]["threads"],
        "physics": {"timestep": c["sim"]["physics"]["timestep"]},
    }
    with pytest.raises(KeyError, match="sim.nope"):
        dag.pick(c, "sim", ["nope"])


def test_chop_params_are_exactly_what_params_reads():
    c = config()
    assert set(dag.chop_params(c)) == {f.name for f in dataclasses.fields(Params)} - {"seed"}
    c2 = copy.deepcopy(c)
    c2["chop"]["datasets"] = ["animals"]
    assert dag.chop_params(c2) == dag.chop_params(c)  # a new dataset does not rerun the others' learning


def test_chop_params_leave_out_the_fields_a_rule_never_reads():
    """mine_layer reads no layer-1 feature key but theta: no attribute of that name in its script or the learning
    modules (none imports the feature extraction), and the vocabulary functions it calls take no Params;
    or_ablation replaces or_grouping in every vocabulary it learns."""
    import ast
    import inspect

    from pipeline.chop import vocabulary
    from pipeline.chop.features import LAYER1_KEYS

    c = config()
    dropped = {r: set(dag.chop_params(c)) - set(dag.chop_params(c, r)) for r in dag.CHOP_UNREAD_KEYS}
    assert dropped == {"mine_layer": set(LAYER1_KEYS) - {"theta"}, "or_ablation": {"or_grouping"}}
    script = ast.parse((ROOT / "workflow/scripts/mine_layer.py").read_text())
    learning = [ast.parse((ROOT / f"pipeline/chop/{m}.py").read_text()) for m in
                ("layers", "grouping", "mining", "selection", "mcec", "mdl", "graphs")]  # fmt: skip
    for tree in [script, *learning]:
        assert not {n.attr for n in ast.walk(tree) if isinstance(n, ast.Attribute)} & dropped["mine_layer"]
    for tree in learning:
        assert "features" not in {a.name for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) for a in n.names}
    calls = {n.attr for n in ast.walk(script) if isinstance(n, ast.Attribute) and ast.unparse(n.value) == "vocabulary"}
    assert calls == {"projections_from_frame", "layer_tables"}
    assert not any("params" in inspect.signature(getattr(vocabulary, f)).parameters for f in calls)
    run = (ROOT / "pipeline/experiments/or_ablation.py").read_text()
    assert "dataclasses.replace(base, or_grouping=grouping)" in run and run.count("base") == 3


def test_growth_params_leave_out_the_choice_of_experiments():
    c = config()
    assert set(dag.growth_params(c)) == set(c["chop_eval"]["growth"]) - {"experiments"}


def test_sim_params_take_only_what_each_script_reads():
    c = config()
    for name in dag.SIM_KEYS:
        dag.sim_params(c, name)  # every listed key exists in the validated config
    # every key of `sim` reaches a rule, or decides which jobs exist (shards) or their resources (threads)
    used = {k.split(".")[0] for keys in dag.SIM_KEYS.values() for k in keys}
    assert set(c["sim"]) - used == {"shards", "candidate_source"}
    c2 = copy.deepcopy(c)
    c2["sim"]["camera"]["width"] += 1  # a camera setting changes the views, not the scenes or the rollouts
    changed = {name for name in dag.SIM_KEYS if dag.sim_params(c2, name) != dag.sim_params(c, name)}
    assert changed == {"render_views"}
    c2 = copy.deepcopy(c)
    c2["sim"]["physics"]["gain_scale"] += 1  # the hand's gains: no hand in the rendered scenes
    assert {name for name in dag.SIM_KEYS if dag.sim_params(c2, name) != dag.sim_params(c, name)} == {"rollout"}
