"""The grasp vector's standardisation (evaluative.standardise_grasp): the training rows' per-feature statistics,
stored in the model file and applied by the network itself, so prediction, the simulated evaluation and the trial
get identical inputs from the same file."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from pipeline.grasping.evaluative import model_files as MF
from pipeline.grasping.evaluative import networks as EV
from pipeline.grasping.evaluative import training as TRN
from pipeline.grasping.evaluative.dataset import GRASP_DIM
from tests.helpers.grasp_data import synthetic_grasp_data

pytestmark = pytest.mark.usefixtures("one_torch_thread")  # tests/conftest.py
SPEC = dict(width=0.0625, image_size=32, init="scratch")


def shifted(data, offset: float, scale: float):
    """The same data with the waypoint numbers moved and stretched (the one-hot left)."""
    g = data.grasp.copy()
    g[:, : EV.GRASP_CONTINUOUS] = g[:, : EV.GRASP_CONTINUOUS] * scale + offset
    return dataclasses.replace(data, grasp=g.astype(np.float32))


def test_grasp_statistics_known_answer():
    g = np.zeros((4, GRASP_DIM), np.float32)
    g[:, 0] = [1, 2, 3, 6]  # mean 3, population std sqrt(3.5)
    g[:, 1] = 0.25  # constant: centred, std taken as 1
    g[:, 270 + np.array([0, 0, 0, 4])] = 1  # one-hot: never scaled
    mean, std = EV.grasp_statistics(g)
    assert mean.dtype == np.float32 and mean.shape == std.shape == (GRASP_DIM,)
    assert mean[0] == pytest.approx(3.0) and std[0] == pytest.approx(np.sqrt(3.5))
    assert mean[1] == pytest.approx(0.25) and std[1] == 1.0
    assert (mean[270:] == 0).all() and (std[270:] == 1).all()
    assert (std[2:270] == 1).all() and (mean[2:270] == 0).all()  # all-zero columns: constant
    empty_mean, empty_std = EV.grasp_statistics(np.zeros((0, GRASP_DIM)))
    assert (empty_mean == 0).all() and (empty_std == 1).all()


def test_head_standardises_the_raw_vector():
    torch.manual_seed(0)
    net = EV.network(EV.ModelSpec("em2", **SPEC)).eval()
    mean, std = np.linspace(-1, 1, GRASP_DIM), np.linspace(0.5, 2, GRASP_DIM)
    net.set_grasp_scaling(mean, std)
    feats = net.stem(torch.randn(2, 3, 32, 32))
    g = torch.randn(2, GRASP_DIM)
    want = net._head(
        feats, (g - torch.as_tensor(mean, dtype=torch.float32)) / torch.as_tensor(std, dtype=torch.float32), None
    )
    torch.testing.assert_close(net.head(feats, g, None), want, rtol=0, atol=0)
    with pytest.raises(ValueError, match="std"):
        net.set_grasp_scaling(mean, np.zeros(GRASP_DIM))


@pytest.mark.parametrize("name", ["em1", "em2"])
def test_training_rows_statistics_stored_and_applied_on_load(name, tmp_path):
    """The statistics are the training rows' (not validation's), in the file's metadata; the loaded network
    predicts exactly as the in-memory one, and differently from the same weights without the scaling."""
    train_data = shifted(synthetic_grasp_data(n_views=8, grasps_per_view=4, size=32, seed=1), 0.5, 3.0)
    val_data = shifted(synthetic_grasp_data(n_views=4, grasps_per_view=4, size=32, seed=2), -4.0, 0.1)
    net = EV.build_model(EV.ModelSpec(name, **SPEC), seed=0)
    TRN.train(net, train_data, val_data, TRN.TrainConfig(epochs=1, batch_size=8, seed=0, standardise_grasp=True))
    g = train_data.grasp.astype(np.float64)
    want_mean, want_std = g[:, :270].mean(0), g[:, :270].std(0)
    assert np.allclose(net.grasp_mean[:270].numpy(), want_mean, atol=1e-5)
    assert np.allclose(net.grasp_std[:270].numpy(), np.where(want_std < EV.MIN_STD, 1, want_std), rtol=1e-5)
    assert (net.grasp_mean[270:] == 0).all() and (net.grasp_std[270:] == 1).all()

    path = MF.save_model(net, tmp_path / "m.pt")
    _, meta = MF.load_state(path)
    np.testing.assert_array_equal(np.asarray(meta["grasp_mean"], np.float32), net.grasp_mean.numpy())
    np.testing.assert_array_equal(np.asarray(meta["grasp_std"], np.float32), net.grasp_std.numpy())
    loaded = MF.load_model(path)
    in_memory = TRN.predict(net, val_data)
    np.testing.assert_array_equal(TRN.predict(loaded, val_data), in_memory)
    np.testing.assert_array_equal(TRN.predict(path, val_data), in_memory)  # predict(path): the same load_model
    loaded.set_grasp_scaling(np.zeros(GRASP_DIM), np.ones(GRASP_DIM))
    assert not np.allclose(TRN.predict(loaded, val_data), in_memory)


def test_raw_training_and_old_files_load_with_the_identity(tmp_path):
    data = synthetic_grasp_data(n_views=4, grasps_per_view=4, size=32, seed=3)
    net = EV.build_model(EV.ModelSpec("em1", **SPEC), seed=0)
    net.set_grasp_scaling(np.ones(GRASP_DIM), np.full(GRASP_DIM, 2.0))  # cleared by a raw training
    TRN.train(net, data, None, TRN.TrainConfig(epochs=1, batch_size=8, standardise_grasp=False))
    assert net.grasp_scaling() is None
    path = MF.save_model(net, tmp_path / "raw.pt")
    assert "grasp_mean" not in MF.load_state(path)[1]
    # a file from before the statistics existed: spec only
    old = MF.save_state(tmp_path / "old.pt", net.state_dict(), {"spec": net.spec.to_dict()})
    loaded = MF.load_model(old)
    assert loaded.grasp_scaling() is None
    np.testing.assert_array_equal(TRN.predict(loaded, data), TRN.predict(net, data))
    bad = MF.save_state(tmp_path / "bad.pt", net.state_dict(), {"spec": net.spec.to_dict(), "grasp_mean": [0.0] * 280})
    with pytest.raises(ValueError, match="only one of"):
        MF.load_model(bad)


def test_trial_scoring_and_prediction_give_the_same_inputs_from_one_file(tmp_path, monkeypatch):
    """The trial's ranker (network_rankers: load_model, then predict on trial_data's GraspData) scores a scene's
    candidates exactly as predict does with the in-memory standardised network on the same GraspData."""
    import pandas as pd

    from pipeline.grasping.evaluation import trial_methods as TM

    torch.manual_seed(0)
    net = EV.network(EV.ModelSpec("em1", **SPEC)).eval()
    train_like = shifted(synthetic_grasp_data(n_views=4, grasps_per_view=4, size=32, seed=5), 0.3, 0.05)
    net.set_grasp_scaling(*EV.grasp_statistics(train_like.grasp))
    path = MF.save_model(net, tmp_path / "em1.pt")
    data = synthetic_grasp_data(n_views=1, grasps_per_view=6, size=32, seed=6)
    data = dataclasses.replace(data, rows=pd.DataFrame({"scene_id": ["s"] * 6, "candidate_id": range(6)}))
    monkeypatch.setattr(
        TM, "trial_data", lambda cands, view, size, crop: data
    )  # the (candidate, view) -> GraspData step
    ranker = TM.network_rankers({"gea1": path})["gea1"]
    want = TRN.predict(net, data)
    np.testing.assert_array_equal(ranker(data.rows, None, np.random.default_rng(0)), want)
    raw = EV.network(EV.ModelSpec("em1", **SPEC)).eval()
    raw.load_state_dict(net.state_dict())
    assert not np.allclose(TRN.predict(raw, data), want)  # the scaling matters here


def test_checkpoint_of_a_raw_run_is_not_resumed_standardised(tmp_path):
    data = synthetic_grasp_data(n_views=4, grasps_per_view=4, size=32, seed=7)
    ckpt = tmp_path / "ckpt.pt"
    TRN.train(EV.build_model(EV.ModelSpec("em1", **SPEC)), data, None, TRN.TrainConfig(epochs=1), checkpoint=ckpt)
    with pytest.raises(ValueError, match="another run"):
        cfg = TRN.TrainConfig(epochs=2, standardise_grasp=True)
        TRN.train(EV.build_model(EV.ModelSpec("em1", **SPEC)), data, None, cfg, checkpoint=ckpt)
    TRN.train(EV.build_model(EV.ModelSpec("em1", **SPEC)), data, None, TRN.TrainConfig(epochs=2), checkpoint=ckpt)
