"""workflow/rules/dag.py, the functions the rule files call while Snakemake builds the DAG: which datasets, which
inputs, what `all` builds per family."""

import copy
import importlib
import sys
from types import SimpleNamespace

import yaml

from pipeline.core.config import validate_config
from tests.conftest import ROOT

if str(ROOT / "workflow" / "rules") not in sys.path:
    sys.path.insert(0, str(ROOT / "workflow" / "rules"))
dag = importlib.import_module("dag")


def config(**chop_eval):
    c = yaml.safe_load((ROOT / "config.yaml").read_text())
    c["chop_eval"] = {**c.get("chop_eval", {}), **chop_eval}
    return validate_config(copy.deepcopy(c))


class Output(SimpleNamespace):
    """A rule's named outputs: attributes, and iterable like Snakemake's."""

    def __iter__(self):
        return iter(vars(self).values())


class Rules(SimpleNamespace):
    """Snakemake's `rules` namespace, as far as dag.py uses it."""

    def has(self, name):
        return hasattr(self, name)


def rule(**output):
    return SimpleNamespace(output=Output(**output))


RULES = Rules(
    prepare_shapes=rule(table="r/shapes/{dataset}/images.parquet", sheet="r/shapes/{dataset}/contact_sheet.png"),
    extract_features=rule(table="r/chop/{dataset}/layer1.parquet"),
    mine_layer=rule(
        realisations="r/chop/{dataset}/layer{layer}/realisations.parquet",
        projections="r/chop/{dataset}/layer{layer}/projections.parquet",
        status="r/chop/{dataset}/layer{layer}/status.json",
    ),
    vocabulary=rule(parts="r/chop/{dataset}/vocabulary/parts.parquet"),
    vocabulary_pictures=rule(index="r/chop/{dataset}/vocabulary/pictures.md"),
    infer=rule(table="r/{dataset}/inference.parquet"),
    retrieve=rule(table="r/{dataset}/retrieval.parquet"),
    classify=rule(table="r/{dataset}/classification.parquet"),
    classification_tables=rule(table="r/classification_summary.parquet"),
    growth=rule(table="r/growth/{experiment}.parquet"),
    or_ablation=rule(table="r/or_ablation.parquet"),
    inspect_realisations=rule(figure="r/{dataset}/inspection.png"),
    object_silhouettes=rule(
        table="r/shapes/objects/images.parquet",
        large="r/shapes/objects/images_large.parquet",
        sheet="r/shapes/objects/contact_sheet.png",
    ),
    make_objects=rule(table="r/objects/objects.parquet"),
    collect_decompositions=rule(table="r/objects/decomposition.parquet"),
    gallery_objects=rule(png="r/objects/gallery.png"),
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
