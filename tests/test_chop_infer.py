"""Issue-4 acceptance: Algorithm 2 on the training images reproduces the realisations found during learning
(Sections 3.2.1-3.2.2), through the learning engineer's public API; plus the timing / summary helpers."""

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


@pytest.fixture(scope="module")
def learned():
    imgs = shapes(36)
    params = layers.Params(beam=20, max_size=4, num_best=20, max_layers=4, seed=5)
    l1 = features.extract_with(imgs, np.arange(len(imgs)), params)
    stack, parts, modes, _ = layers.learn(l1, params)
    return imgs, l1, stack, vocabulary.Vocabulary(parts, modes, params)


def test_inference_on_training_images_reproduces_learning(learned):
    imgs, l1, stack, vocab = learned
    assert len(stack) >= 2, "the toy data should give at least one learned layer above layer 1"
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
    real, edges = inference.infer(l1, vocab, return_edges=True)
    extra = inference.top_layer_edges(real, edges, vocab)
    top = int(real.layer.max())
    assert extra.empty or (extra.layer == top).all()
    assert inference.top_layer_edges(real, pd.concat([edges, extra]), vocab).empty
    split = pd.Series(["train"] * 30 + ["test"] * 6, index=range(36))
    s = inference.summary(real, split)
    assert s[(s.layer == 1)].realisations.sum() == len(l1)
    d = retrieval.image_descriptors(real, pd.concat([edges, extra]), np.arange(36), sorted(real.layer.unique()), 4)
    assert d.shape == (36, 4 * real.layer.nunique()) and np.abs(d[:, :4]).sum() > 0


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
