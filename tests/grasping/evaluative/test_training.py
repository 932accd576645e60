"""Training and prediction of EM1/EM2 (thesis 5.3, Eq. 5.9): learning, resumption, determinism, early stopping,
state files loaded with weights_only=True, preprocessing."""

from __future__ import annotations

import dataclasses
import logging
import math

import numpy as np
import pandas as pd
import pytest
import torch

from pipeline.grasping.evaluative.model_files import load_model, load_state, save_model, save_state
from pipeline.grasping.evaluative.networks import IMAGENET_MEAN, IMAGENET_STD, ModelSpec, build_model, network
from pipeline.grasping.evaluative.preprocessing import preprocess, stem_features
from pipeline.grasping.evaluative.pretraining import pretrain_backbone
from pipeline.grasping.evaluative.training import METRIC_COLUMNS, TrainConfig, predict, train
from tests.helpers.grasp_data import synthetic_grasp_data

SMALL = dict(width=0.125, image_size=32)
TIMING = ["images_per_s", "seconds"]


pytestmark = pytest.mark.usefixtures("one_torch_thread")  # tests/conftest.py


def small_model(name: str, init: str = "scratch", seed: int = 0, **kw):
    spec = ModelSpec(name, init=init, **{**SMALL, **kw})
    backbone = None
    torch.manual_seed(100 + seed)
    if init != "scratch":
        net = network(dataclasses.replace(spec, init="scratch"))
        backbone = {k: v for k, v in net.state_dict().items() if k.startswith(net.backbone_prefixes)}
    return build_model(spec, backbone, seed=seed)


def same_state(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


# Each arch's budget learns the rule on every one of 12 seeds measured (val acc >= 0.98; pretraining's
# brightness 1.0 on 19 of 20): the median of three seeds keeps the bound far from one trajectory's rounding,
# which differs between machines of one kind.
@pytest.mark.parametrize("name,lr,epochs", [("em1", 3e-3, 12), ("em2", 1e-3, 10)])
def test_learns_image_and_grasp_interaction(name, lr, epochs):
    """success iff (bright view) XOR (h_0 > 0): needs both pathways; chance is 50 %."""
    tr = synthetic_grasp_data(n_views=64, grasps_per_view=16, size=64, seed=0)
    va = synthetic_grasp_data(n_views=16, grasps_per_view=16, size=64, seed=1)
    pretrain_acc, val_acc, predict_acc = [], [], []
    for seed in range(3):
        cfg = TrainConfig(epochs=4, batch_size=8, lr=3e-3, seed=seed)
        backbone, pm = pretrain_backbone(name, 0.125, 64, tr, va, cfg)  # view class = brightness
        pretrain_acc.append(pm["val_acc"].iloc[-1])
        model = build_model(ModelSpec(name, 0.125, 64, "pretrain"), backbone, seed=seed)
        _, metrics = train(model, tr, va, TrainConfig(epochs=epochs, batch_size=32, lr=lr, patience=0, seed=seed))
        val_acc.append(metrics["val_acc"].max())
        predict_acc.append(((predict(model, va) > 0.5) == va.label.astype(bool)).mean())
    assert np.median(pretrain_acc) > 0.9, pretrain_acc
    assert np.median(val_acc) > 0.95, val_acc
    assert np.median(predict_acc) > 0.95, predict_acc


def test_metrics_table_and_logging(caplog):
    data = synthetic_grasp_data(8, 4, 32, seed=0)
    with caplog.at_level(logging.INFO, logger="pipeline.grasping.evaluative.training"):
        state, m = train(small_model("em1", "pretrain"), data, data, TrainConfig(epochs=2, batch_size=8))
    assert list(m.columns) == METRIC_COLUMNS and list(m["epoch"]) == [1, 2]
    assert (m["device"] == "cpu").all() and (m["images_per_s"] > 0).all()
    assert m[["val_recall_success", "val_recall_failure"]].notna().all().all()
    assert any("em1 epoch 2/2" in r.message and "img/s" in r.message for r in caplog.records)
    assert any("frozen features of 8 views" in r.message for r in caplog.records)


@pytest.mark.parametrize("name,init", [("em1", "pretrain"), ("em2", "scratch")])
def test_resume_after_interruption_equals_uninterrupted_run(name, init, tmp_path):
    tr, va = synthetic_grasp_data(8, 4, 32, seed=0), synthetic_grasp_data(4, 4, 32, seed=1)
    cfg = TrainConfig(epochs=3, batch_size=8, lr=1e-3, patience=0)
    ref_state, ref = train(small_model(name, init), tr, va, cfg, checkpoint=tmp_path / "ref.ckpt")

    def killed_after_epoch_2(row):
        if row["epoch"] == 2:
            raise KeyboardInterrupt  # the job dies after epoch 2's checkpoint

    ckpt = tmp_path / "run.ckpt"
    with pytest.raises(KeyboardInterrupt):
        train(small_model(name, init), tr, va, cfg, checkpoint=ckpt, callback=killed_after_epoch_2)
    # the rerun builds a fresh model (another seed even): everything comes from the checkpoint
    state, m = train(small_model(name, init, seed=5), tr, va, cfg, checkpoint=ckpt)
    assert same_state(state, ref_state)
    pd.testing.assert_frame_equal(m.drop(columns=TIMING), ref.drop(columns=TIMING))
    # a third run finds the work done and returns the same
    state3, m3 = train(small_model(name, init), tr, va, cfg, checkpoint=ckpt)
    assert same_state(state3, ref_state) and len(m3) == 3


def test_resume_refuses_another_runs_checkpoint(tmp_path):
    data = synthetic_grasp_data(4, 2, 32)
    ckpt = tmp_path / "c.ckpt"
    train(small_model("em1"), data, None, TrainConfig(epochs=1, batch_size=4), checkpoint=ckpt)
    with pytest.raises(ValueError, match="another run"):
        train(small_model("em1"), data, None, TrainConfig(epochs=2, batch_size=4, lr=0.5), checkpoint=ckpt)


@pytest.mark.parametrize("name", ["em1", "em2"])
def test_same_seed_same_weights(name):
    data = synthetic_grasp_data(6, 4, 32, seed=2)
    cfg = TrainConfig(epochs=2, batch_size=4, seed=3)
    a, ma = train(small_model(name, "scratch", seed=1), data, data, cfg)
    b, mb = train(small_model(name, "scratch", seed=1), data, data, cfg)
    assert same_state(a, b)
    pd.testing.assert_frame_equal(ma.drop(columns=TIMING), mb.drop(columns=TIMING))
    c, _ = train(small_model(name, "scratch", seed=1), data, data, dataclasses.replace(cfg, seed=4))
    assert not same_state(a, c)  # the seed orders the batches


def test_early_stopping_keeps_best_validation_weights():
    tr = synthetic_grasp_data(16, 8, 32, seed=0)
    va = dataclasses.replace(tr, label=1 - tr.label)  # learning the training labels makes validation worse
    model = small_model("em1", "pretrain")
    _, m = train(model, tr, va, TrainConfig(epochs=30, batch_size=16, lr=3e-3, patience=2))
    best = int(m["val_loss"].idxmin())
    assert len(m) == best + 3 < 30  # stopped two epochs without improvement after the best
    # the model holds the best epoch's weights: its validation loss is that epoch's (Eq. 5.9, weights 1)
    p = predict(model, va)
    ce = -np.mean(np.where(va.label == 1, np.log(p), np.log1p(-p)))
    assert math.isclose(ce, m["val_loss"].iloc[best], rel_tol=1e-4)


def test_weighted_loss_ignores_zero_weight_grasps():
    data = synthetic_grasp_data(4, 4, 32, seed=0)
    w = data.weight.copy()
    w[::2] = 0.0
    flipped = data.label.copy()
    flipped[::2] = 1 - flipped[::2]  # what zero-weight grasps say must not matter
    cfg = TrainConfig(epochs=1, batch_size=16)
    a, _ = train(small_model("em1", "pretrain"), dataclasses.replace(data, weight=w), None, cfg)
    b, _ = train(small_model("em1", "pretrain"), dataclasses.replace(data, weight=w, label=flipped), None, cfg)
    assert same_state(a, b)


def test_state_files_load_with_weights_only(tmp_path):
    data = synthetic_grasp_data(5, 3, 32, seed=4)
    model = small_model("em2", "pretrain").eval()
    path = save_model(model, tmp_path / "em2.pt", epochs=3)
    raw = torch.load(path, weights_only=True)  # plain tensors and text, nothing pickled
    assert set(raw) == {"state_dict", "meta"}
    state, meta = load_state(path)
    assert meta["spec"] == {"name": "em2", "width": 0.125, "image_size": 32, "init": "pretrain"} and meta["epochs"] == 3
    again = load_model(path)
    assert again.spec == model.spec and same_state(again.state_dict(), model.state_dict())
    np.testing.assert_array_equal(predict(path, data), predict(model, data))
    save_state(tmp_path / "bare.pt", {"x": torch.ones(2)})
    assert load_state(tmp_path / "bare.pt")[1] == {}
    with pytest.raises(ValueError, match="no model spec"):
        load_model(tmp_path / "bare.pt")


def test_preprocess_normalises_and_resizes():
    img = np.zeros((1, 8, 8, 3), np.uint8)
    img[..., 0] = 255
    x = preprocess(img, 8)
    assert x.shape == (1, 3, 8, 8)
    assert torch.allclose(x[0, 0], torch.full((8, 8), (1 - IMAGENET_MEAN[0]) / IMAGENET_STD[0]))
    assert torch.allclose(x[0, 1], torch.full((8, 8), -IMAGENET_MEAN[1] / IMAGENET_STD[1]))
    y = preprocess(np.repeat(np.repeat(img, 2, 1), 2, 2), 8)  # 16 px stored, 8 px network: resized
    torch.testing.assert_close(y, x)


def test_config_from_dict_rejects_typos():
    assert TrainConfig.from_dict({"epochs": 3}).epochs == 3
    with pytest.raises(ValueError, match="epoch"):
        TrainConfig.from_dict({"epoch": 3})
    with pytest.raises(ValueError):
        TrainConfig(optimizer="rmsprop")


def test_sgd_and_pretrain_checkpoint(tmp_path):
    data = synthetic_grasp_data(8, 1, 32, seed=0, n_classes=3)
    cfg = TrainConfig(epochs=2, batch_size=4, optimizer="sgd", lr=1e-2)
    bb, m = pretrain_backbone("resnet50", 0.125, 32, data, data, cfg, checkpoint=tmp_path / "p.ckpt")
    assert list(m["epoch"]) == [1, 2] and (tmp_path / "p.ckpt").exists()
    bb2, m2 = pretrain_backbone("em2", 0.125, 32, data, data, cfg, checkpoint=tmp_path / "p.ckpt")  # resumed: done
    assert same_state(bb, bb2) and m2["val_loss"].tolist() == m["val_loss"].tolist()
    build_model(ModelSpec("em2", 0.125, 32, "pretrain"), bb)


def test_stem_features_in_chunks_equal_one_pass():
    data = synthetic_grasp_data(5, 1, 48, seed=6)
    model = small_model("em2", "pretrain").eval()
    feats = stem_features(model, data.images, torch.device("cpu"), batch=2, store="cpu")
    with torch.no_grad():
        ref = model.stem(preprocess(data.images, 32))
    torch.testing.assert_close(feats, ref, rtol=1e-4, atol=1e-4)  # batch size changes the summation order
