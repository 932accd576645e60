"""The Section 3.5 classification descriptor (pipeline.experiments.descriptor): per-block normalisation, the
invariance of each frame to the transformations it normalises, to numerical precision; the plain bag of parts."""

import numpy as np
import pandas as pd
import pytest

from pipeline.experiments import descriptor as DESC

THETA = 6
GRIDS = (1, 2, 4, 7)


def _config(seed=0, n=40):
    """An asymmetric synthetic layer-1 configuration (anisotropic, skewed: its Procrustes frame is defined)
    and a few layer-2 parts placed among its points."""
    rng = np.random.default_rng(seed)
    x = rng.normal(0, 3.0, n)
    y = rng.normal(0, 1.2, n) + 0.05 * x**2
    part = rng.integers(0, THETA, n)
    return x, y, part


def _table(x, y, part, image=0):
    l1 = pd.DataFrame({"layer": 1, "image": image, "x_img": x, "y_img": y, "part": part})
    l2 = pd.DataFrame(
        {"layer": 2, "image": image, "x_img": x[::5], "y_img": y[::5], "part": np.arange(len(x[::5])) % 3}
    )
    return pd.concat([l1, l2], ignore_index=True)


def _descriptor(table, frames, rotation_layers=(1, 2)):
    b = DESC.pyramid_blocks(table, [0], {1: THETA, 2: 3}, (28, 28), frames, GRIDS, rotation_layers)
    return b.assemble(frames, GRIDS).toarray()[0]


def _rotate(x, y, a):
    c, s = np.cos(a), np.sin(a)
    return c * x - s * y, s * x + c * y


def test_blocks_are_square_rooted_and_unit_norm():
    x, y, part = _config()
    b = DESC.pyramid_blocks(_table(x + 14, y + 14, part), [0], {1: THETA, 2: 3}, (28, 28), ["raw"], (1, 2))
    whole = b.block(("raw", 1, 1)).toarray()[0]
    counts = np.bincount(part, minlength=THETA)
    np.testing.assert_allclose(whole, np.sqrt(counts) / np.linalg.norm(np.sqrt(counts)))
    quad = b.block(("raw", 1, 2)).toarray()[0].reshape(4, THETA)
    norms = np.linalg.norm(quad, axis=1)
    assert np.allclose(norms[norms > 0], 1.0) and (norms > 0).sum() >= 2
    # layer weights scale whole blocks; weight 0 drops them
    w = b.assemble(["raw"], [1], {1: 1.0, 2: 0.5}).toarray()[0]
    assert w.shape == (THETA + 3,) and np.isclose(np.linalg.norm(w[THETA:]), 0.5)
    assert b.assemble(["raw"], [1], {1: 1.0, 2: 0.0}).shape == (1, THETA)


@pytest.mark.parametrize("frame", ["translation", "scale", "rotation"])
def test_each_frame_is_invariant_to_what_it_normalises(frame):
    x, y, part = _config()
    ref = _descriptor(_table(x + 14, y + 14, part), [frame])
    moved = _descriptor(_table(x + 9.25, y + 16.5, part), [frame])  # translation: every normalised frame
    np.testing.assert_allclose(moved, ref, atol=1e-12)
    if frame in ("scale", "rotation"):
        scaled = _descriptor(_table(1.7 * x + 14, 1.7 * y + 14, part), [frame])
        np.testing.assert_allclose(scaled, ref, atol=1e-12)
    if frame == "rotation":
        # a rotation by k * 180 / theta degrees turns every orientation label by k bins; any other angle turns
        # the frame too, and the soft labels follow it
        for k in range(1, 2 * THETA):
            xr, yr = _rotate(x, y, k * np.pi / THETA)
            turned = _descriptor(_table(0.8 * xr + 12, 0.8 * yr + 15, (part + k) % THETA), [frame])
            np.testing.assert_allclose(turned, ref, atol=1e-12)


def test_frames_are_not_invariant_beyond_their_own_transformations():
    x, y, part = _config()
    ref = {f: _descriptor(_table(x + 14, y + 14, part), [f]) for f in DESC.FRAMES}
    moved = _descriptor(_table(x + 9, y + 16, part), ["raw"])
    assert np.abs(moved - ref["raw"]).max() > 0.1
    scaled = _descriptor(_table(1.7 * x + 14, 1.7 * y + 14, part), ["translation"])
    assert np.abs(scaled - ref["translation"]).max() > 0.1
    xr, yr = _rotate(x, y, np.pi / 2)
    turned = _descriptor(_table(xr + 14, yr + 14, (part + 3) % THETA), ["scale"])
    assert np.abs(turned - ref["scale"]).max() > 0.1


def test_image_frames_track_a_rotation_and_skip_empty_images():
    x, y, _ = _config(3)
    fr = DESC.image_frames(np.r_[x, x], np.r_[y, y], np.repeat([0, 2], len(x)), 3)
    assert fr.scale[1] == 1.0 and fr.angle[1] == 0.0  # image 1 has no points
    for a in (0.3, 2.0, 4.0):
        xr, yr = _rotate(x, y, a)
        fa = DESC.image_frames(xr + 5, yr - 2, np.zeros(len(x), int), 1)
        assert np.isclose(np.mod(fa.angle[0] - fr.angle[0] - a + np.pi, 2 * np.pi), np.pi)
        np.testing.assert_allclose(fa.scale[0], fr.scale[0])


def test_settings_grid():
    s = DESC.settings({"frame_sets": [["raw"], ["raw", "rotation"]], "grids": [[1, 2]], "upper_weights": [0.25, 1]})
    assert len(s) == 4 and s[1] == {"frames": ["raw"], "grid": [1, 2], "upper_weight": 1.0}
    assert DESC.layer_weights([1, 2, 3, 4], 0.5) == {1: 1.0, 2: 1.0, 3: 0.5, 4: 0.5}


# ----------------------------------------------------------------------------------------------
# Per-part shape spaces (after [158]): leaf configurations, Procrustes mean, four distances, soft counts
# ----------------------------------------------------------------------------------------------
def _similar(z, scale=1.0, angle=0.0, shift=0j):
    return scale * np.exp(1j * angle) * z + shift


def _shapes(seed=0, n=30, m=5):
    """Noisy copies of one asymmetric m-point shape, each placed, sized and turned at random."""
    rng = np.random.default_rng(seed)
    base = np.array([0, 3, 2 + 2j, -1 + 3j, -2 - 1j, 1 - 2j][:m])
    z = base + 0.2 * (rng.normal(size=(n, m)) + 1j * rng.normal(size=(n, m)))
    return _similar(z, rng.uniform(0.5, 2, (n, 1)), rng.uniform(0, 2 * np.pi, (n, 1)), rng.normal(0, 9, (n, 1)))


def test_shape_distances_are_invariant_to_their_transformations_and_zero_at_the_mean():
    mu, size = DESC.procrustes_mean(_shapes())
    assert np.isclose(np.linalg.norm(mu), 1) and np.isclose(mu.sum(), 0)
    z = _shapes(1, 12)
    ref = DESC.shape_distances(z, mu, size)
    assert (ref > 1e-3).all()
    kinds = {k: i for i, k in enumerate(DESC.SHAPE_KINDS)}
    invariant = {  # transformation -> the kinds that must not change
        "translation": ("euclidean", "preshape", "partial", "full"),
        "scale": ("preshape", "full"),
        "rotation": ("partial", "full"),
    }
    moved = {
        "translation": _similar(z, shift=4.5 - 7j),
        "scale": _similar(z, scale=1.8, shift=2j),
        "rotation": _similar(z, angle=1.1, shift=-3),
    }
    for t, zt in moved.items():
        d = DESC.shape_distances(zt, mu, size)
        for k, i in kinds.items():
            if k in invariant[t]:
                np.testing.assert_allclose(d[:, i], ref[:, i], atol=1e-12, err_msg=f"{k} under {t}")
            else:
                assert np.abs(d[:, i] - ref[:, i]).max() > 1e-3, f"{k} should change under {t}"
    # the mean shape itself (at the mean size): every distance 0; moved by what each ignores, still 0
    at_mean = (size * mu)[None]
    np.testing.assert_allclose(DESC.shape_distances(at_mean, mu, size), 0, atol=1e-7)
    np.testing.assert_allclose(DESC.shape_distances(_similar(at_mean, 2.0, 0.0, 5), mu, size)[0, [1, 3]], 0, atol=1e-7)
    np.testing.assert_allclose(DESC.shape_distances(_similar(at_mean, 1.0, 2.0, 5), mu, size)[0, [2, 3]], 0, atol=1e-7)


def test_procrustes_mean_of_similar_copies_is_their_shape():
    base = np.array([0, 3, 2 + 2j, -1 + 3j, -2 - 1j])
    rng = np.random.default_rng(4)
    copies = _similar(base[None], rng.uniform(0.5, 2, (8, 1)), rng.uniform(0, 6, (8, 1)), rng.normal(0, 5, (8, 1)))
    mu, _ = DESC.procrustes_mean(copies)
    np.testing.assert_allclose(DESC.shape_distances(base[None], mu, 1.0)[0, 3], 0, atol=1e-7)  # full Procrustes
    np.testing.assert_allclose(DESC.shape_distances(copies, mu, 1.0)[:, 3], 0, atol=1e-7)


def _hierarchy(z):
    """Realisations of one layer-2 part (3 leaves each) and one layer-3 part over two of them, per image."""
    rows, n = [], len(z)
    for i in range(n):
        for j in range(3):
            rows.append((1, 3 * i + j, i, z[i, j], j, []))
    for i in range(n):
        rows.append((2, 2 * i, i, z[i].mean(), 0, [3 * i, 3 * i + 1, 3 * i + 2]))
        rows.append((2, 2 * i + 1, i, z[i, :2].mean(), 1, [3 * i + 1, 3 * i]))
    for i in range(n):
        rows.append((3, i, i, 0j, 0, [2 * i + 1, 2 * i]))
    t = pd.DataFrame(rows, columns=["layer", "rid", "image", "p", "part", "children"])
    return t.assign(x_img=np.real(t.p), y_img=np.imag(t.p)).drop(columns="p")


def test_leaf_configurations_follow_children_order_and_soft_counts_are_exp_weights():
    z = _shapes(2, 6, 3)
    t = _hierarchy(z)
    conf = DESC.leaf_configurations(t)
    assert set(conf) == {(2, 0, 3), (2, 1, 2), (3, 0, 5)}
    rows, leaves = conf[(3, 0, 5)]
    assert (t.layer.to_numpy()[rows] == 3).all()
    np.testing.assert_allclose(leaves, np.c_[z[:, 1], z[:, 0], z[:, 0], z[:, 1], z[:, 2]])
    np.testing.assert_allclose(conf[(2, 0, 3)][1], z)
    model = DESC.fit_shape_model(t)
    w = DESC.soft_counts(t, model)
    assert w.shape == (len(t), 4) and (w[t.layer == 1] == 1).all() and (w > 0).all() and (w <= 1).all()
    mu, size, s2 = model.means[(2, 0, 3)]
    d = DESC.shape_distances(z, mu, size)
    np.testing.assert_allclose(w[conf[(2, 0, 3)][0]], np.exp(-(d**2) / s2))
    # a soft-count pseudo-frame: layers >= 2 only, raw positions, per-block unit norm
    b = DESC.pyramid_blocks(t, np.arange(6), {1: 3, 2: 2, 3: 1}, (28, 28), ["full"], (1,), shape_model=model)
    assert set(b.blocks) == {("full", 2, 1), ("full", 3, 1)}
    np.testing.assert_allclose(np.linalg.norm(b.block(("full", 2, 1)).toarray(), axis=1), 1)


def test_config_blocks_fit_the_mean_shapes_on_the_training_images_only():
    t = _hierarchy(_shapes(5, 6, 3))
    pyr = {"frame_sets": [["raw"], ["raw", "partial"]], "grids": [[1], [1, 2]], "rotation_layers": [1], "box": 2.0}
    ppl = {1: 3, 2: 2, 3: 1}
    blocks, frames, grids = DESC.config_blocks(t, np.arange(6), [0, 1, 2], ppl, (28, 28), pyr)
    assert frames == ["raw", "partial"] and grids == [1, 2]
    train = DESC.fit_shape_model(t[t.image < 3])
    ref = DESC.pyramid_blocks(t, np.arange(6), ppl, (28, 28), frames, grids, shape_model=train)
    every = DESC.pyramid_blocks(t, np.arange(6), ppl, (28, 28), frames, grids)  # fitted on all six images
    key = ("partial", 2, 1)
    np.testing.assert_allclose(blocks.block(key).toarray(), ref.block(key).toarray())
    assert np.abs(blocks.block(key).toarray() - every.block(key).toarray()).max() > 1e-6


def test_bag_of_parts():
    real = pd.DataFrame({"layer": [1, 1, 1, 2], "image": [5, 5, 6, 5], "part": [0, 2, 2, 1]})
    h = DESC.bag_of_parts(real, [6, 5, 4], {1: 3, 2: 2})
    assert h.shape == (3, 4 + 3)
    np.testing.assert_allclose(h[0, :4], [0, 0, 1, np.log(2)])
    np.testing.assert_allclose(h[1, :4], [0.5, 0, 0.5, np.log(3)])
    np.testing.assert_allclose(h[1, 4:], [0, 1, np.log(2)])
    np.testing.assert_allclose(h[2], 0)


def test_bag_of_parts_spatial_pyramid():
    # image 7: part 0 top-left, part 1 twice bottom-right (an 8 x 8 image, 2 x 2 cells)
    real = pd.DataFrame({"layer": [1, 1, 1], "image": [7, 7, 7], "part": [0, 1, 1],
                         "x_img": [1.0, 6.0, 7.0], "y_img": [2.0, 5.0, 6.5]})  # fmt: skip
    h = DESC.bag_of_parts(real, [7], {1: 2}, grid=(1, 2), image_size=(8, 8))
    assert h.shape == (1, 2 + 4 * 2 + 1)
    np.testing.assert_allclose(h[0, :2], [1 / 3, 2 / 3])  # the plain bag
    cells = h[0, 2:10].reshape(4, 2)  # cell (row-major) x part
    np.testing.assert_allclose(cells, [[1 / 3, 0], [0, 0], [0, 0], [0, 2 / 3]])
    assert h[0, -1] == pytest.approx(np.log(4))
    with pytest.raises(ValueError, match="image_size"):
        DESC.bag_of_parts(real, [7], {1: 2}, grid=(2,))
