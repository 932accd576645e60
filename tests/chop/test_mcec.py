"""MCEC and modes (pipeline/chop/mcec.py, Section 3.3.2, Eq. 3.2)."""

import numpy as np
import pytest

from pipeline.chop import mcec


def blobs(rng, centres, n=150, sd=0.6):
    pts = np.concatenate([np.round(rng.normal(c, sd, (n, 2))) for c in centres]).astype(int)
    return np.clip(pts, -7, 7)


@pytest.mark.parametrize(
    "centres", [[(-5, -5), (5, 5)], [(-5, -5), (5, 4), (-4, 5)], [(-5, -5), (5, 5), (-5, 5), (5, -5)]]
)
@pytest.mark.parametrize("alpha", [1.0, 2.0])
def test_mcec_finds_the_number_of_separated_blobs(centres, alpha):
    p = blobs(np.random.default_rng(0), centres)
    z = np.zeros(len(p), int)
    modes = mcec.learn_modes(z, z, p[:, 0], p[:, 1], rad=7, layer=1, c0=10, alpha=alpha)
    assert len(modes) == len(centres) < 10
    found = sorted(zip(modes.mu_x.round().astype(int), modes.mu_y.round().astype(int)))
    assert found == sorted(centres)


def test_all_pairs_batched_and_labels_by_mahalanobis():
    rng = np.random.default_rng(1)
    a = blobs(rng, [(-4, 0), (4, 0)])
    b = blobs(rng, [(0, -4), (0, 4), (5, 5)])
    c = np.r_[np.zeros(len(a), int), np.ones(len(b), int)]
    pts = np.r_[a, b]
    modes = mcec.learn_modes(c, c, pts[:, 0], pts[:, 1], rad=7, layer=1)
    assert modes.groupby("centre").size().tolist() == [2, 3]
    table = mcec.ModeTable.from_modes(modes, 7)
    lab = table.label(np.array([0, 0, 1, 5]), np.array([0, 0, 1, 5]), np.array([-4, 4, 5, 0]), np.array([0, 0, 5, 0]))
    m0 = modes[modes.centre == 0].set_index("mode")
    assert m0.loc[lab[0], "mu_x"] < 0 < m0.loc[lab[1], "mu_x"]
    assert lab[3] == -1  # no modes for an unseen pair


def test_single_sample_pair_gets_one_mode():
    modes = mcec.learn_modes(np.array([2]), np.array([3]), np.array([1]), np.array([-2]), rad=7, layer=2)
    assert len(modes) == 1 and modes.mu_x[0] == 1 and modes.mu_y[0] == -2 and modes.cov_xx[0] > 0
