"""The Section 3.5 classification descriptor (pipeline.experiments.descriptor): per-block normalisation and the
invariance of each frame to the transformations it normalises, to numerical precision."""

import numpy as np
import pandas as pd
import pytest

from pipeline.experiments import descriptor as D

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
    b = D.pyramid_blocks(table, [0], {1: THETA, 2: 3}, (28, 28), frames, GRIDS, rotation_layers)
    return b.assemble(frames, GRIDS).toarray()[0]


def _rotate(x, y, a):
    c, s = np.cos(a), np.sin(a)
    return c * x - s * y, s * x + c * y


def test_blocks_are_square_rooted_and_unit_norm():
    x, y, part = _config()
    b = D.pyramid_blocks(_table(x + 14, y + 14, part), [0], {1: THETA, 2: 3}, (28, 28), ["raw"], (1, 2))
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
    ref = {f: _descriptor(_table(x + 14, y + 14, part), [f]) for f in D.FRAMES}
    moved = _descriptor(_table(x + 9, y + 16, part), ["raw"])
    assert np.abs(moved - ref["raw"]).max() > 0.1
    scaled = _descriptor(_table(1.7 * x + 14, 1.7 * y + 14, part), ["translation"])
    assert np.abs(scaled - ref["translation"]).max() > 0.1
    xr, yr = _rotate(x, y, np.pi / 2)
    turned = _descriptor(_table(xr + 14, yr + 14, (part + 3) % THETA), ["scale"])
    assert np.abs(turned - ref["scale"]).max() > 0.1


def test_image_frames_track_a_rotation_and_skip_empty_images():
    x, y, _ = _config(3)
    fr = D.image_frames(np.r_[x, x], np.r_[y, y], np.repeat([0, 2], len(x)), 3)
    assert fr.scale[1] == 1.0 and fr.angle[1] == 0.0  # image 1 has no points
    for a in (0.3, 2.0, 4.0):
        xr, yr = _rotate(x, y, a)
        fa = D.image_frames(xr + 5, yr - 2, np.zeros(len(x), int), 1)
        assert np.isclose(np.mod(fa.angle[0] - fr.angle[0] - a + np.pi, 2 * np.pi), np.pi)
        np.testing.assert_allclose(fa.scale[0], fr.scale[0])


def test_settings_grid():
    s = D.settings({"frame_sets": [["raw"], ["raw", "rotation"]], "grids": [[1, 2]], "upper_weights": [0.25, 1]})
    assert len(s) == 4 and s[1] == {"frames": ["raw"], "grid": [1, 2], "upper_weight": 1.0}
    assert D.layer_weights([1, 2, 3, 4], 0.5) == {1: 1.0, 2: 1.0, 3: 0.5, 4: 0.5}
