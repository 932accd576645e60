"""evaluative.seeds (each network trained with several seeds; the first is the main run) and the per-network
evaluative.standardise_grasp: the config's validation, the DAG helpers, and the job list of a dry run."""

import copy
from types import SimpleNamespace

import pytest

from pipeline.config import validate_config
from pipeline.core.config import ConfigError
from tests.conftest import ROOT, rule, run_snakemake, workflow_dag

dag = workflow_dag()

RULES = SimpleNamespace(
    build_dataset=rule(grasps="r/dataset/{split}.parquet", views="r/dataset/{split}_views.parquet"),
    train=rule(weights="r/models/{model}.pt", val_predictions="r/predictions/{model}/val.parquet"),
    train_seed=rule(weights="r/models/seeds/{seed}/{model}.pt",
                    val_predictions="r/predictions/seeds/{seed}/{model}/val.parquet"),
    predict=rule(table="r/predictions/{model}/{split}.parquet"),
    predict_seed=rule(table="r/predictions/seeds/{seed}/{model}/{split}.parquet"),
)  # fmt: skip


BASE = validate_config({"grasping": {"baseline": False}})  # validated once: the helpers read these keys only


def config(**evaluative):
    c = copy.deepcopy(BASE)
    c["evaluative"] |= evaluative
    return c


@pytest.mark.parametrize(
    "evaluative, key",
    [
        ({"seeds": []}, "evaluative.seeds"),
        ({"seeds": [-1]}, "evaluative.seeds.0"),
        ({"standardise_grasp": {"em3": True}}, "evaluative.standardise_grasp"),
    ],
)
def test_bad_seeds_and_standardise_name_the_key(evaluative, key):
    with pytest.raises(ConfigError, match=rf"{key.replace('.', '[.]')}:"):
        validate_config({"evaluative": evaluative})


def test_standardise_is_resolved_per_network():
    assert [dag.standardise_for(config(standardise_grasp=True), m) for m in ("em1", "em2")] == [True, True]
    mixed = config(standardise_grasp={"em1": True})  # a network left out: false
    assert [dag.standardise_for(mixed, m) for m in ("em1", "em2")] == [True, False]
    assert dag.train_params(mixed, "em2")["standardise_grasp"] is False
    # the other network's setting is not in this one's params, so changing it does not rerun this one
    assert dag.train_params(config(standardise_grasp={"em1": False}), "em2") == dag.train_params(mixed, "em2")


def test_the_first_seed_is_the_single_seed_run():
    """With [0] or [0, 3, 4]: the same first-seed files, train seed and inputs; only the other seeds are added."""
    one, three = config(seeds=[0]), config(seeds=[0, 3, 4])
    assert dag.network_seed(one, SimpleNamespace(model="em1")) == dag.network_seed(three, SimpleNamespace()) == 0
    assert dag.network_seed(three, SimpleNamespace(model="em1", seed="3")) == 3
    ev1, ev3 = dag.evaluate_simulation_inputs(one, RULES), dag.evaluate_simulation_inputs(three, RULES)
    assert ev1 == {"grasps": "r/dataset/test.parquet", "pred_em1": "r/predictions/em1/test.parquet",
                   "pred_em2": "r/predictions/em2/test.parquet", "train": "r/dataset/train.parquet",
                   "val_em1": "r/predictions/em1/val.parquet", "val_em2": "r/predictions/em2/val.parquet"}  # fmt: skip
    assert {k: ev3[k] for k in ev1} == ev1
    assert ev3["seed4_test_em2"] == "r/predictions/seeds/4/em2/test.parquet" and len(ev3) == len(ev1) + 8
    assert ev3["seed4_val_em2"] == "r/predictions/seeds/4/em2/val.parquet"  # the seed's own accuracy thresholds
    rd = dag.ranking_diagnostics_inputs(three, RULES)
    assert rd["val_em1"] == "r/predictions/em1/val.parquet"
    assert rd["seed3_val_em1"] == "r/predictions/seeds/3/em1/val.parquet" and "seed3_test_em1" in rd
    assert not any(k.startswith("seed") for k in dag.ranking_diagnostics_inputs(one, RULES))
    first = config(seeds=[7, 0])  # the first seed is the main run's, whatever its value
    assert dag.network_seed(first, SimpleNamespace(model="em1")) == 7
    assert "seed0_test_em1" in dag.evaluate_simulation_inputs(first, RULES)


def test_the_seeds_reach_the_job_list(tmp_path):
    """A dry run of the default DAG (config.yaml's evaluative.seeds): one extra training and test prediction per
    network and extra seed, the main run's jobs and the pretraining once per network, the ranking diagnostics."""
    import yaml

    evaluative = yaml.safe_load((ROOT / "config.yaml").read_text())["evaluative"]
    seeds, networks = evaluative["seeds"], evaluative.get("models", BASE["evaluative"]["models"])
    out = run_snakemake("-n", "--quiet", "rules", "all", cwd=tmp_path).stdout
    counts = {p[0]: int(p[1]) for p in (line.split() for line in out.splitlines()) if len(p) == 2 and p[1].isdigit()}
    models = len(networks)
    assert len(seeds) > 1 and counts["train_seed"] == counts["predict_seed"] == models * (len(seeds) - 1)
    assert counts["train"] == counts["predict"] == models
    assert counts["pretrain_backbone"] == len(set(networks) - {"eml"})  # EM-L trains from random weights
    assert counts["ranking_diagnostics"] == counts["evaluate_simulation"] == 1
