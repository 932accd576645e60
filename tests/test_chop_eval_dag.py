"""DAG helpers of the CHOP evaluation stages: which datasets, whether object silhouettes are used, the targets."""

import copy

import yaml

from pipeline import chop_eval_dag
from pipeline.core.config import validate_config
from tests.conftest import ROOT


def config(**chop_eval):
    c = yaml.safe_load((ROOT / "config.yaml").read_text())
    c["chop_eval"] = {**c.get("chop_eval", {}), **chop_eval}
    return validate_config(copy.deepcopy(c))


def test_use_objects_follows_shapes_datasets_unless_set():
    c = config()
    assert chop_eval_dag.use_objects(c) == ("objects" in c["shapes"]["datasets"])
    assert chop_eval_dag.use_objects(config(use_objects=True)) is True
    assert "objects" in chop_eval_dag.growth_inputs(config(use_objects=True), "results")
    assert list(chop_eval_dag.growth_inputs(config(use_objects=False), "results")) == ["animals"]


def test_datasets_need_inference_and_a_vocabulary():
    c = config(infer_datasets=["animals", "convex"], classify_datasets=["convex", "mnist_rot", "animals"])
    assert chop_eval_dag.datasets(c, "classify_datasets") == ["convex", "animals"]
    c["chop"]["datasets"] = ["animals"]
    assert chop_eval_dag.datasets(c, "classify_datasets") == ["animals"]


def test_targets_expand_per_dataset_and_experiment():
    from types import SimpleNamespace

    outputs = {
        "infer": ["r/{dataset}/inference.parquet"],
        "retrieve": ["r/{dataset}/retrieval.parquet"],
        "classify": ["r/{dataset}/classification.parquet"],
        "classification_tables": ["r/classification_summary.parquet"],
        "growth": ["r/growth/{experiment}.parquet"],
        "or_ablation": ["r/or_ablation.parquet"],
        "inspect": SimpleNamespace(figure="r/{dataset}/inspection.png"),
    }
    c = config(infer_datasets=["animals"], retrieve_datasets=["animals"], classify_datasets=["animals"])
    t = chop_eval_dag.targets(c, outputs)
    assert "r/animals/classification.parquet" in t and "r/animals/inspection.png" in t
    assert {f"r/growth/{e}.parquet" for e in ("classes", "objects", "views")} <= set(t)
    assert not any("convex" in f for f in t)
