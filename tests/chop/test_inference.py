"""Algorithm 2 (Section 3.2.2, pipeline/chop/inference.py): a hand-built vocabulary finds exactly the realisations
worked out by hand in a drawn image; on the training images inference reproduces learning's realisations
(Sections 3.2.1-3.2.2); plus the timing, summary, top-layer edge and agreement helpers around it."""

import numpy as np
import pandas as pd
import pytest

from pipeline.chop import features, inference, layers, vocabulary
from pipeline.experiments import retrieval
from pipeline.shapes.datasets import combine_shapes


def shapes(n: int, seed: int = 0) -> np.ndarray:
    """Silhouettes with repeated structure (rectangles, L-shapes and triangles), so learning finds >= 2 layers."""
    import cv2

    rng = np.random.default_rng(seed)
    out = np.zeros((n, 28, 28), np.uint8)
    for i in range(n):
        kind = i % 3
        x0, y0 = rng.integers(3, 9, size=2)
        w, h = rng.integers(10, 16, size=2)
        if kind == 0:
            out[i, y0 : y0 + h, x0 : x0 + w] = 255
        elif kind == 1:
            out[i, y0 : y0 + h, x0 : x0 + 5] = 255
            out[i, y0 + h - 5 : y0 + h, x0 : x0 + w] = 255
        else:
            pts = np.array([[x0, y0 + h], [x0 + w, y0 + h], [x0 + w // 2, y0]], np.int32)
            cv2.fillPoly(out[i], [pts], 255)
    return out


def pairs_of_shapes(n: int) -> np.ndarray:
    """Two `shapes` side by side in a 32 x 64 image, so the third layer still has edges between them."""
    a, b = shapes(n, 0), shapes(n, 1)[np.roll(np.arange(n), 1)]
    out = np.zeros((n, 32, 64), np.uint8)
    out[:, 2:30, 2:30] = a
    out[:, 2:30, 34:62] = b
    return out


@pytest.fixture(scope="module")
def learned():
    """Three layers, stopping because no layer-3 candidate compresses (min_support 20): the layer-3 modes exist,
    so inference's top layer has labelled edges that `infer` itself does not return."""
    imgs = pairs_of_shapes(36)
    params = layers.Params(beam=20, max_size=4, num_best=20, min_support=20, max_layers=6, seed=5)
    l1 = features.extract_with(imgs, np.arange(len(imgs)), params)
    stack, parts, modes, status = layers.learn(l1, params)
    assert "no candidate compresses the layer-3 graph" in status[-1]["reason"]
    return imgs, l1, stack, vocabulary.Vocabulary(parts, modes, params)


# ------------------------------------------------------------------ a hand-built vocabulary, a drawn image
def hbar(img, cx, cy):
    """A 5 x 3 horizontal bar centred at (cx, cy): layer-1 features (cx, cy -+ 2) of part 3 (gradient along y)."""
    img[cy - 1 : cy + 2, cx - 2 : cx + 3] = 255


def vbar(img, cx, cy):
    """A 3 x 5 vertical bar centred at (cx, cy): layer-1 features (cx -+ 2, cy) of part 0 (gradient along x)."""
    img[cy - 2 : cy + 3, cx - 1 : cx + 2] = 255


H_BARS = [(10, 10), (40, 14), (12, 44)]  # the first two have a vertical bar 10 px right and 2 px down
V_BARS = [(20, 12), (50, 16), (46, 48)]


def hand_vocabulary() -> vocabulary.Vocabulary:
    """Omega by hand (theta 6, rad 7, downsampling 0.5).

    Layer 2: part 0 = a horizontal bar (centre label 3, a label-3 node below it: layer-1 mode (3, 3, 0), mean
    offset (0, 4)); part 1 = a vertical bar (centre 0, a label-0 node to its right: mode (0, 0, 0), offset (4, 0));
    part 2 = a vertical-edge centre with a horizontal edge 5 px above (mode (0, 3, 0)), absent from the image.
    Mode 1 of each same-label pair is the reverse offset, so a bar's second feature is no centre of part 0 or 1.
    Layer 3: part 0 = a horizontal bar with a vertical bar (5, 1) layer-2 cells away (mode (0, 1, 0)).
    """
    cov = dict(cov_xx=0.5, cov_xy=0.0, cov_yy=0.5, weight=1)
    modes = pd.DataFrame(
        [
            dict(layer=1, centre=3, node=3, mode=0, mu_x=0.0, mu_y=4.0, **cov),
            dict(layer=1, centre=3, node=3, mode=1, mu_x=0.0, mu_y=-4.0, **cov),
            dict(layer=1, centre=0, node=0, mode=0, mu_x=4.0, mu_y=0.0, **cov),
            dict(layer=1, centre=0, node=0, mode=1, mu_x=-4.0, mu_y=0.0, **cov),
            dict(layer=1, centre=0, node=3, mode=0, mu_x=0.0, mu_y=-5.0, **cov),
            dict(layer=2, centre=0, node=1, mode=0, mu_x=5.0, mu_y=1.0, **cov),
        ]
    )
    parts = pd.DataFrame(
        [dict(layer=1, part=i, label=i, centre=-1, node_labels=[], edge_labels=[]) for i in range(6)]
        + [
            dict(layer=2, part=0, label=0, centre=3, node_labels=[3], edge_labels=[0]),
            dict(layer=2, part=1, label=1, centre=0, node_labels=[0], edge_labels=[0]),
            dict(layer=2, part=2, label=2, centre=0, node_labels=[3], edge_labels=[0]),
            dict(layer=3, part=0, label=0, centre=0, node_labels=[1], edge_labels=[0]),
        ]
    )
    return vocabulary.Vocabulary(
        parts, modes, layers.Params(nms_radius=2.0)
    )  # the expected realisations were counted at radius 2


def drawn_image() -> np.ndarray:
    img = np.zeros((64, 64), np.uint8)
    for c in H_BARS:
        hbar(img, *c)
    for c in V_BARS:
        vbar(img, *c)
    return img[None]


def test_hand_built_vocabulary_finds_exactly_the_expected_realisations():
    vocab = hand_vocabulary()
    l1 = features.extract_with(drawn_image(), [0], vocab.params)
    expected_l1 = {(x, y + d, 3) for x, y in H_BARS for d in (-2, 2)} | {
        (x + d, y, 0) for x, y in V_BARS for d in (-2, 2)
    }
    assert set(zip(l1.x, l1.y, l1.part)) == expected_l1 and len(l1) == 12  # the drawing gives the known layer 1

    real = inference.infer(l1, vocab)
    by_layer = {layer: g.set_index("rid") for layer, g in real.groupby("layer")}
    assert sorted(by_layer) == [1, 2, 3]

    def child_xy(layer, row):  # a realisation's children as (x, y) one layer down
        below = by_layer[layer - 1]
        return [(int(below.x[c]), int(below.y[c])) for c in row.children]

    # layer 2: one horizontal-bar realisation per horizontal bar, centred on its top feature; one vertical-bar
    # realisation per vertical bar, centred on its left feature; part 2 nowhere. Position = mean of the nodes,
    # halved and floored; x_img, y_img = the mean in pixels.
    want2 = {((x // 2, y // 2), 0, (float(x), float(y)), ((x, y - 2), (x, y + 2))) for x, y in H_BARS}
    want2 |= {((x // 2, y // 2), 1, (float(x), float(y)), ((x - 2, y), (x + 2, y))) for x, y in V_BARS}
    got2 = {
        ((r.x, r.y), r.part, (r.x_img, r.y_img), tuple(child_xy(2, r))) for r in by_layer[2].itertuples(index=False)
    }
    assert got2 == want2 and (by_layer[2].label == by_layer[2].part).all()

    # layer 3: a horizontal bar with its vertical bar, in the first two pairs only (the third pair is too far
    # apart); position = mean of the layer-2 cells, halved and floored.
    want3 = set()
    for (hx, hy), (vx, vy) in zip(H_BARS[:2], V_BARS[:2]):
        cells = ((hx // 2, hy // 2), (vx // 2, vy // 2))
        mean = ((cells[0][0] + cells[1][0]) / 2, (cells[0][1] + cells[1][1]) / 2)
        want3.add(((int(mean[0] // 2), int(mean[1] // 2)), ((hx + vx) / 2, (hy + vy) / 2), cells))
    got3 = {((r.x, r.y), (r.x_img, r.y_img), tuple(child_xy(3, r))) for r in by_layer[3].itertuples(index=False)}
    assert got3 == want3 and len(by_layer[3]) == 2 and (by_layer[3].part == 0).all()
    assert want3 == {((3, 2), (15.0, 11.0), ((5, 5), (10, 6))), ((11, 3), (45.0, 15.0), ((20, 7), (25, 8)))}

    # a vertical bar moved out of its mode's reach (offset (8, 1) layer-2 cells) loses its layer-3 realisation
    img = drawn_image()
    img[0, 10:15, 19:22] = 0
    vbar(img[0], 26, 12)
    moved = inference.infer(features.extract_with(img, [0], vocab.params), vocab)
    assert (moved.layer == 3).sum() == 1 and (moved.layer == 2).sum() == 6


def test_inference_on_training_images_reproduces_learning(learned):
    imgs, l1, stack, vocab = learned
    assert len(stack) == 3, "the toy data should give two learned layers above layer 1"
    real = inference.infer(l1, vocab)
    cols = ["rid", "image", "x", "y", "part", "label"]
    for layer, r in enumerate(stack, start=1):
        learned_tab = layers.realisations_table(r, layer).to_pandas()
        inferred = real[real.layer == layer].reset_index(drop=True)
        assert len(inferred) == len(learned_tab), f"layer {layer}"
        pd.testing.assert_frame_equal(inferred[cols], learned_tab[cols], check_dtype=False)
        assert [list(c) for c in inferred.children] == [list(c) for c in learned_tab.children]
    assert real.layer.max() == len(stack)


def test_per_image_inference_equals_batched(learned):
    imgs, l1, _, vocab = learned
    batched = inference.infer(l1, vocab)
    for i in (0, 7, 20):
        alone = inference.infer(features.extract_with(imgs[i][None], [i], vocab.params), vocab)
        a = alone.groupby("layer").size()
        b = batched[batched.image == i].groupby("layer").size()
        pd.testing.assert_series_equal(a, b, check_names=False)


def test_timing_summary_and_top_layer_edges(learned):
    imgs, l1, _, vocab = learned
    t = inference.timed(imgs[:4], np.arange(4), ["test"] * 4, vocab)
    assert list(t.columns) == inference.TIMING_SCHEMA.names and (t.total_ms > 0).all()
    assert (t.n_layer1 == l1.groupby("image").size().reindex(range(4), fill_value=0).to_numpy()).all()
    assert inference.timing_notes(t)[0].startswith("Per-image inference (4 test images") and not inference.timing_notes(
        t.iloc[:0]
    )
    real, edges = inference.infer(l1, vocab, return_edges=True)
    top = int(real.layer.max())
    assert top == 3 and not (edges.layer == top).any()  # infer stops: no parts above layer 3
    extra = inference.top_layer_edges(real, edges, vocab)
    assert len(extra) > 0 and (extra.layer == top).all() and (extra.edge_label >= 0).all()
    # every edge joins two layer-3 realisations of one image within rad (Eq. 3.1), labelled by the layer-3 modes
    r3 = real[real.layer == top].set_index("rid")
    assert (r3.image[extra.src].to_numpy() == extra.image).all() and (
        r3.image[extra.dst].to_numpy() == extra.image
    ).all()
    dx = r3.x[extra.dst].to_numpy() - r3.x[extra.src].to_numpy()
    dy = r3.y[extra.dst].to_numpy() - r3.y[extra.src].to_numpy()
    assert (dx**2 + dy**2 <= vocab.params.rad**2).all()
    assert inference.top_layer_edges(real, pd.concat([edges, extra]), vocab).empty
    split = pd.Series(["train"] * 30 + ["test"] * 6, index=range(36))
    s = inference.summary(real, split)
    assert s[(s.layer == 1)].realisations.sum() == len(l1)
    d = retrieval.image_descriptors(real, pd.concat([edges, extra]), np.arange(36), sorted(real.layer.unique()), 4)
    assert d.shape == (36, 4 * real.layer.nunique()) and np.abs(d[:, :4]).sum() > 0
    assert np.abs(d[:, 8:]).sum() > 0  # the top layer's descriptors come from the extra edges


def test_learn_vocabulary_and_combine():
    imgs = shapes(12)
    params = layers.Params(beam=10, max_size=3, num_best=10, max_layers=3)
    parts, vocab, status = vocabulary.learn_vocabulary(imgs, params)
    assert (parts.layer == 1).sum() == params.theta and vocab.n_layers == parts.layer.max()
    a = (pd.DataFrame({"class_name": ["x", "y"], "split": "train"}), imgs[:2])
    b = (pd.DataFrame({"class_name": ["mug"], "split": "test", "object_id": ["m0"]}), np.zeros((1, 56, 56), np.uint8))
    meta, im = combine_shapes([a, b])
    assert im.shape == (3, 28, 28) and meta.label.tolist() == [0, 1, 2] and "object_id" in meta


def test_agreement_table(learned):
    _, l1, stack, vocab = learned
    real = inference.infer(l1, vocab)
    learned_tab = pd.concat([layers.realisations_table(r, i + 1).to_pandas() for i, r in enumerate(stack)])
    check = inference.agreement(real, learned_tab)
    assert check.reproduced.all() and len(check) == len(stack)
    broken = inference.agreement(real[~((real.layer == 2) & (real.image == real.image.min()))], learned_tab)
    assert not broken.reproduced.all()
