"""Section 6.3's hybrid (pipeline.experiments.hybrid): CHOP's layer-2 parts rendered as conv kernels put their mass
at the sub-parts' offsets and channels, the CHOP start really is in the network's weights (conv1 then reproduces
layer 1's pair responses), the random start is the same network with the same random weights elsewhere, and the
config keys validate with errors that name them."""

import copy

import numpy as np
import pandas as pd
import pytest
import yaml

from pipeline.chop import features
from pipeline.experiments import hybrid
from tests.conftest import ROOT

THETA = 6
CHOP = {"theta": THETA, "filter_size": 7, "filter_sigma": 1.0}
NET = {"channels": 4, "kernel": 7, "hidden": 8}


def vocab():
    """One layer-2 part: centre orientation 0, peripheral orientation 2 at (+4, -2) pixels, orientation 5 at
    (-2, +4) (modes of layer 1 with tiny covariances), plus a second part with the centre alone."""
    parts = pd.DataFrame(
        {
            "layer": [1, 2, 2],
            "part": [0, 0, 1],
            "centre": [-1, 0, 3],
            "node_labels": [[], [2, 5], []],
            "edge_labels": [[], [1, 0], []],
        }
    )
    modes = pd.DataFrame(
        {
            "layer": [1, 1, 1],
            "centre": [0, 0, 0],
            "node": [2, 2, 5],
            "mode": [0, 1, 0],
            "mu_x": [9.0, 4.0, -2.0],
            "mu_y": [9.0, -2.0, 4.0],
            "cov_xx": [1e-4] * 3,
            "cov_xy": [0.0] * 3,
            "cov_yy": [1e-4] * 3,
        }
    )
    return parts, modes


def test_layer2_part_renders_mass_at_its_subparts_offsets_and_channels():
    parts, modes = vocab()
    subs = hybrid.part_offsets(parts, modes)
    assert [s[0] for s in subs[0]] == [0, 2, 5] and subs[0][1][1:3] == (4.0, -2.0)  # mode 1, not mode 0
    k = hybrid.layer2_kernels(subs, THETA, 7, scale=0.5, bump_sigma=0.2)
    assert k.shape == (2, 2 * THETA, 7, 7)
    # offsets halved by conv1's pool: centre at (3, 3); orientation 2 at dx +2, dy -1 -> row 2, column 5;
    # orientation 5 at dx -1, dy +2 -> row 5, column 2; in both polarity channels; nothing elsewhere
    expect = {(0, 3, 3), (2, 2, 5), (5, 5, 2)}
    for c, row, col in expect:
        for ch in (c, c + THETA):
            assert k[0, ch].argmax() == row * 7 + col and k[0, ch, row, col] > 0.7
    assert np.isclose(k[0].sum(), 6.0, atol=1e-3)  # unit mass per sub-part and polarity
    assert np.allclose(k[0, [1, 3, 4, 7, 9, 10]], 0) and np.allclose(k[1, [0, 1, 2, 4, 5]], 0)
    # correlating the kernel with a map that has the sub-parts at those offsets peaks at the part's centre
    import torch

    fmap = np.zeros((1, 2 * THETA, 15, 15), np.float32)
    fmap[0, 0, 7, 7] = fmap[0, 2, 6, 9] = fmap[0, 5, 9, 6] = 1.0
    out = torch.nn.functional.conv2d(torch.from_numpy(fmap), torch.from_numpy(k[:1]), padding=3)[0, 0].numpy()
    assert np.unravel_index(out.argmax(), out.shape) == (7, 7)
    # normalised: zero mean, the default init's norm
    n = hybrid.normalise(k)
    assert np.allclose(n.reshape(2, -1).mean(1), 0, atol=1e-7)
    assert np.allclose(np.linalg.norm(n.reshape(2, -1), axis=1), hybrid.DEFAULT_NORM)


def test_chop_start_is_loaded_into_the_weights_and_conv1_reproduces_layer1():
    import torch

    parts, modes = vocab()
    w1, w2 = hybrid.chop_kernels(parts, modes, CHOP, NET["channels"], NET["kernel"], 0.5)
    chop, n = hybrid.make_net("chop", 3, CHOP, NET, w1, w2, seed=5)
    rand, n0 = hybrid.make_net("random", 3, CHOP, NET, w1, w2, seed=5)
    assert (n, n0) == (2, 0)
    assert torch.equal(chop[0].weight, torch.from_numpy(w1)) and torch.equal(chop[3].weight[:2], torch.from_numpy(w2))
    assert not torch.allclose(rand[0].weight, chop[0].weight)
    # channels the vocabulary does not fill, and the head, keep the random start: the same in both networks
    assert torch.equal(chop[3].weight[2:], rand[3].weight[2:]) and torch.equal(chop[8].weight, rand[8].weight)
    # after the ReLU, a filter and its negation sum to |f_i * s|: CHOP's layer-1 responses, up to each filter's
    # scale (normalise gives every kernel the same L2 norm; the bank's filters have the same L1 norm)
    img = np.zeros((1, 28, 28), np.uint8)
    img[0, 8:20, 10:18] = 255
    x = torch.from_numpy(img[:, None].astype(np.float32) / 255.0)
    with torch.no_grad():
        r = torch.relu(chop[0](x))[0].numpy()
    got = r[:THETA] + r[THETA:]
    want = features.responses(img, THETA, 7, 1.0)[0]
    scale = got.max((1, 2), keepdims=True) / want.max((1, 2), keepdims=True)
    assert want.max() > 0.1 and np.allclose(got, want * scale, atol=1e-4 * got.max())
    # the ablation's start: conv1 from CHOP, conv2 as the random start's
    l1, n1 = hybrid.make_net("chop_layer1", 3, CHOP, NET, w1, w2, seed=5)
    assert n1 == 0 and torch.equal(l1[0].weight, chop[0].weight) and torch.equal(l1[3].weight, rand[3].weight)
    # a vocabulary that stopped at layer 1: conv1 from CHOP, all of conv2 random
    w1b, w2b = hybrid.chop_kernels(parts[parts.layer == 1], modes, CHOP, NET["channels"], NET["kernel"], 0.5)
    assert w2b.shape == (0, 2 * THETA, 7, 7) and hybrid.make_net("chop", 3, CHOP, NET, w1b, w2b, seed=5)[1] == 0
    with pytest.raises(ValueError, match="unknown start"):
        hybrid.make_net("pretrained", 3, CHOP, NET, w1, w2, seed=5)


def test_epochs_to_target_and_summary():
    assert hybrid.epochs_to([0.1, 0.5, 0.7, 0.65], 0.6) == 2.0 and np.isnan(hybrid.epochs_to([0.1, 0.2], 0.6))
    runs = pd.DataFrame({"dataset": "d", "init": ["chop"] * 2 + ["random"] * 2, "seed": [0, 1, 0, 1], "target": 0.6,
                         "epochs_to_target": [2.0, 4.0, np.nan, 6.0], "test_accuracy": [0.8, 0.7, 0.6, 0.6],
                         "best_val_accuracy": 0.7})  # fmt: skip
    s = hybrid.summarise(runs).set_index("init")
    assert s.loc["chop", "epochs_to_target_mean"] == 3.0 and s.loc["random", "reached"] == 1
    assert s.loc["chop", "test_accuracy_mean"] == pytest.approx(0.75)
    assert "1/2" in hybrid.markdown(s.reset_index(), 20)


def test_hybrid_config_keys_validate_and_errors_name_them():
    from pipeline.config import validate_config
    from pipeline.core.config import ConfigError

    config = yaml.safe_load((ROOT / "config.yaml").read_text())
    h = validate_config(copy.deepcopy(config))["chop_eval"]["hybrid"]
    assert h["datasets"] == ["mnist_rot", "animals"] and h["seeds"] == [0, 1, 2] and h["target_accuracy"] == 0.6
    thesis = yaml.safe_load((ROOT / "profiles" / "mnist_rot_thesis.yaml").read_text())
    assert thesis["chop_eval"]["hybrid"]["datasets"] == ["mnist_rot"]
    bad = {"kernel": 4, "target_accuracy": 1.5, "seeds": [], "bump_sigma": 0}
    config["chop_eval"]["hybrid"].update(bad)
    with pytest.raises(ConfigError) as err:
        validate_config(config)
    for key in bad:  # one validation names every bad key
        assert f"chop_eval.hybrid.{key}" in str(err.value), key
