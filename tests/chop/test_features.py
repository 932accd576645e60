"""Layer-1 features (pipeline/chop/features.py, Section 3.3.1) and image graphs (pipeline/chop/graphs.py, Eq. 3.1)."""

import numpy as np

from pipeline.chop import features, graphs


def test_filter_pairs_and_gabors():
    bank = features.filter_bank(6, 7, 1.0)
    assert bank.shape == (6, 7, 7)
    assert np.allclose(bank.sum(axis=(1, 2)), 0, atol=1e-12)  # zero mean: flat regions give no response
    assert features.gabor_filters(6).shape[0] == 6


def test_polarity_invariance_and_orientation():
    img = np.zeros((1, 28, 28), np.uint8)
    img[0, 4:24, 14:] = 128  # a vertical edge (and short horizontal ones), away from the right border
    img[0, 4:24, 24:] = 0
    a = features.extract(img)
    inv = np.where(img[0] > 0, 0, 128).astype(np.uint8)[None]
    inv[0, :, :4] = inv[0, :, 24:] = inv[0, :4] = inv[0, 24:] = 0  # the same contour, other polarity
    b = features.extract(inv)
    assert len(a) > 0
    va = a[a.x.between(12, 15) & a.y.between(7, 20)]
    vb = b[b.x.between(12, 15) & b.y.between(7, 20)]
    assert len(va) >= 3 and (va.part == 0).all()  # gradient along x -> orientation bin 0
    assert va[["x", "y", "part"]].reset_index(drop=True).equals(vb[["x", "y", "part"]].reset_index(drop=True))


def test_nms_spacing_and_blank_images():
    img = np.zeros((3, 28, 28), np.uint8)
    img[0, 6:22, 6:22] = 255
    img[2, 10:18, 4:24] = 255
    f = features.extract(img, np.array([10, 11, 12]), nms_radius=2)
    assert set(f.image) == {10, 12}  # image 11 is blank: no rows, no crash
    for _, sub in f.groupby("image"):
        p = sub[["x", "y"]].to_numpy()
        d = np.sqrt(((p[:, None] - p[None]) ** 2).sum(-1)) + np.eye(len(p)) * 99
        assert d.min() > 2  # suppression radius 2


def test_edges_stay_inside_images_and_radius():
    image = np.array([0, 0, 0, 1, 1])
    x = np.array([0, 7, 20, 0, 3])
    y = np.array([0, 0, 0, 0, 4])
    src, dst = graphs.build_edges(image, x, y, 7)
    pairs = set(zip(src.tolist(), dst.tolist()))
    assert pairs == {(0, 1), (1, 0), (3, 4), (4, 3)}
