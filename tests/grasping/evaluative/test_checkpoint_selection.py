"""The checkpoint train keeps (thesis 5.5; evaluative.select_on): the epoch with the best validation mean
within-scene AUC by default, the best validation loss with `loss`, patience counted on that metric, the best value
checkpointed for a resume; and train[model]'s validation predictions (one row per val grasp, the dataset's labels)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from pipeline.core.formats import load_torch, read_metadata, read_parquet, write_parquet
from pipeline.core.seeds import derive_seed
from pipeline.core.stats import mean_scene_auc, scene_auc
from pipeline.grasping.evaluative import dataset as DS
from pipeline.grasping.evaluative import training as TRN
from pipeline.grasping.evaluative.networks import ModelSpec, build_model
from tests.grasping.evaluative.test_dataset import synthetic_split
from tests.helpers.grasp_data import synthetic_grasp_data
from tests.helpers.train_script import run_train_script

pytestmark = pytest.mark.usefixtures("one_torch_thread")  # tests/conftest.py

# per epoch: (val loss, val scene AUC); they disagree: loss is best at epoch 2, scene AUC at epoch 4
SCRIPTED = [(0.60, 0.55), (0.40, 0.60), (0.45, 0.70), (0.50, 0.80), (0.55, 0.65), (0.70, 0.50)]


def scripted_fit(select, patience=0, checkpoint=None, epochs=6):  # len(SCRIPTED)
    """fit with a one-parameter model whose weight after epoch e is e, and a scripted evaluation."""
    model = torch.nn.Linear(1, 1, bias=False)
    state = {"epoch": 0}

    def step(idx):
        with torch.no_grad():
            model.weight.fill_(state["epoch"] + 1)
        model.weight.grad = torch.zeros_like(model.weight)
        return 0.0, 0.0, 1.0

    def evaluate():
        state["epoch"] += 1
        loss, auc = SCRIPTED[state["epoch"] - 1]
        return {"val_loss": loss, "val_scene_auc": auc}

    cfg = TRN.TrainConfig(epochs=epochs, batch_size=4, patience=patience, optimizer="sgd", lr=1e-9, select_on=select)
    best, log = TRN.fit(what="t", model=model, n_train=4, step=step, evaluate=evaluate, config=cfg,
                        device=torch.device("cpu"), meta={}, columns=TRN.METRIC_COLUMNS, checkpoint=checkpoint,
                        logger=TRN.LOG, callback=None, select=TRN.SELECT_ON[select])  # fmt: skip
    return float(best["weight"]), log, model


def test_selection_keeps_the_best_scene_auc_epoch_not_the_best_loss():
    kept, log, model = scripted_fit("scene_auc")
    assert kept == 4 and float(model.weight.detach()) == 4  # the model ends holding the kept weights
    assert list(log["val_scene_auc"]) == [a for _, a in SCRIPTED]
    kept, _, _ = scripted_fit("loss")
    assert kept == 2


def test_patience_counts_epochs_without_a_better_selection_metric(tmp_path):
    # scene AUC: best at 4, then 5 and 6 are worse -> with patience 2 it stops after epoch 6 (loss would stop at 4)
    kept, log, _ = scripted_fit("scene_auc", patience=2, checkpoint=tmp_path / "c.ckpt")
    assert kept == 4 and list(log["epoch"]) == [1, 2, 3, 4, 5, 6]
    c = load_torch(tmp_path / "c.ckpt")
    assert c["best_val"] == pytest.approx(-0.80) and c["bad_epochs"] == 2 and c["done"]
    kept, log, _ = scripted_fit("loss", patience=2)
    assert kept == 2 and list(log["epoch"]) == [1, 2, 3, 4]


def test_resume_keeps_the_best_metric(tmp_path):
    ck = tmp_path / "c.ckpt"
    scripted_fit("scene_auc", checkpoint=ck, epochs=4)  # interrupted after epoch 4 (best so far: 4)
    model = torch.nn.Linear(1, 1, bias=False)
    evals = iter(SCRIPTED[4:])

    def step(idx):
        model.weight.grad = torch.zeros_like(model.weight)
        return 0.0, 0.0, 1.0

    def evaluate():
        loss, auc = next(evals)
        return {"val_loss": loss, "val_scene_auc": auc}

    cfg = TRN.TrainConfig(epochs=6, batch_size=4, patience=0, optimizer="sgd", lr=1e-9, select_on="scene_auc")
    best, log = TRN.fit(what="t", model=model, n_train=4, step=step, evaluate=evaluate, config=cfg,
                        device=torch.device("cpu"), meta={}, columns=TRN.METRIC_COLUMNS, checkpoint=ck,
                        logger=TRN.LOG, callback=None, select=TRN.SELECT_ON["scene_auc"])  # fmt: skip
    assert float(best["weight"]) == 4 and list(log["epoch"]) == [1, 2, 3, 4, 5, 6]


def test_a_scene_auc_tie_is_broken_by_the_lower_loss(monkeypatch):
    monkeypatch.setitem(globals(), "SCRIPTED", [(0.6, 0.9), (0.5, 1.0), (0.3, 1.0), (0.4, 1.0)])
    kept, _, _ = scripted_fit("scene_auc", epochs=4)
    assert kept == 3


def test_train_logs_the_val_scene_auc_and_it_is_the_mean_within_scene_auc():
    tr, va = synthetic_grasp_data(8, 4, 32, seed=0), synthetic_grasp_data(8, 8, 32, seed=1)
    model = build_model(ModelSpec("em1", 0.125, 32, "scratch"), None, seed=0)
    _, log = TRN.train(model, tr, va, TRN.TrainConfig(epochs=2, batch_size=8, patience=0))
    assert log["val_scene_auc"].notna().all() and list(log.columns) == TRN.METRIC_COLUMNS
    # the kept weights (the last epoch here only if it is the best) reproduce the logged value
    best = log["val_scene_auc"].idxmax()
    p = TRN.predict(model, va)
    assert mean_scene_auc(va.rows["scene_id"].to_numpy(), va.label, p) == pytest.approx(log.loc[best, "val_scene_auc"])


def test_mean_scene_auc_known_answer():
    scene = np.array(["a"] * 4 + ["b"] * 3 + ["c"] * 2)
    label = np.array([1, 0, 1, 0, 1, 0, 0, 1, 1])
    score = np.array([0.9, 0.1, 0.2, 0.3, 0.5, 0.5, 0.4, 0.1, 0.2])
    # a: pairs (0.9 vs .1,.3: 2 wins) (0.2 vs .1 win, vs .3 loss) = 3/4; b: tie 1/2 and win 1 -> 3/4; c: one outcome
    assert list(scene_auc(scene, label, score)["auc"].fillna(-1)) == [0.75, 0.75, -1]
    assert mean_scene_auc(scene, label, score) == 0.75
    assert np.isnan(mean_scene_auc(scene[-2:], label[-2:], score[-2:]))


def test_train_script_writes_one_val_prediction_per_val_grasp_with_the_datasets_labels(tmp_path):
    scenes, views, cands, rolls, catalog = synthetic_split("train", n_scenes=12, n_cand=8, size=32)
    params = {"image_size": 32, "val_fraction": 0.34, "balance": "weight", "score_view": "assigned"}
    b = DS.build_split("train", scenes, views, cands, rolls, catalog, params, np.random.default_rng(0))
    gp, vp = tmp_path / "g.parquet", tmp_path / "v.parquet"
    write_parquet(b.grasps, gp, DS.DATASET_SCHEMA)
    write_parquet(b.views, vp, DS.DATASET_VIEW_SCHEMA)
    out = run_train_script(tmp_path, gp, vp)
    pred = read_parquet(out["val_predictions"])
    val = b.grasps[b.grasps["part"] == "val"]
    assert len(val) and list(pred.columns) == ["scene_id", "candidate_id", "p_success", "label"]
    assert len(pred) == len(val) and not pred.duplicated(["scene_id", "candidate_id"]).any()
    m = pred.merge(val[["scene_id", "candidate_id", "label"]], on=["scene_id", "candidate_id"], suffixes=("", "_ds"))
    assert len(m) == len(val) and (m["label"] == m["label_ds"]).all()
    assert pred["p_success"].between(0, 1).all()
    assert not Path(out["weights"] + ".checkpoint").exists()  # the train script removes it once done
    # network seed 0 (evaluative.seeds' default) trains from the stage's own stream, as before seeds were a list
    assert read_metadata(out["val_predictions"])["seed"] == str(derive_seed(0, "train", "em1"))
