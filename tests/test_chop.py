"""Layer-wise learning, next layer and inference (pipeline/chop/layers.py, pipeline/chop/inference.py; Algorithms 1-2,
Sections 3.3.4-3.3.6)."""

import cv2
import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.chop import features, inference, vocabulary
from pipeline.chop import layers as chop


def composite() -> np.ndarray:
    """A corner (L) beside a T-junction, 24 x 24."""
    t = np.zeros((24, 24), np.uint8)
    cv2.line(t, (2, 4), (2, 16), 255, 2)
    cv2.line(t, (2, 16), (10, 16), 255, 2)
    cv2.line(t, (13, 4), (21, 4), 255, 2)
    cv2.line(t, (17, 4), (17, 16), 255, 2)
    return t


def tiled(n=60, seed=0):
    """2 x 2 slots of 32 px, each holding the composite with probability 0.65: the composite is identical
    wherever it appears, the arrangement of composites varies from image to image."""
    rng = np.random.default_rng(seed)
    out = np.zeros((n, 64, 64), np.uint8)
    for i in range(n):
        for a in range(2):
            for b in range(2):
                if rng.random() < 0.65:
                    out[i, 32 * a + 4 : 32 * a + 28, 32 * b + 4 : 32 * b + 28] = composite()
    return out


@pytest.fixture(scope="module")
def mnist_small():
    from pipeline.shapes import datasets as shapes

    imgs = shapes.load_mnist("resources")["train_images"][:80]
    imgs = imgs.copy()
    imgs[5] = 0  # an empty image is carried as empty
    return features.extract(imgs, np.arange(100, 180))


@settings(max_examples=40, deadline=None)
@given(
    st.lists(
        st.tuples(st.integers(0, 3), st.integers(0, 2), st.integers(0, 4), st.integers(0, 4)), min_size=0, max_size=60
    ),
    st.integers(0, 2**32),
)
def test_max_pooling_is_idempotent(rows, seed):
    a = np.array(rows, np.int64).reshape(-1, 4)
    pri = chop.pool_priority(seed, 2, a[:, 0], a[:, 1], a[:, 2], a[:, 3], a[:, 1])
    keep = chop.max_pool(a[:, 0], a[:, 1], a[:, 2], a[:, 3], pri)
    b = a[keep]
    assert len(np.unique(b, axis=0)) == len(b) == len(np.unique(a, axis=0))  # one per (image, label, cell)
    again = chop.max_pool(b[:, 0], b[:, 1], b[:, 2], b[:, 3], pri[keep])
    assert np.array_equal(b[again], b)  # idempotent (and already in canonical order)


def test_planted_composite_is_learned():
    imgs = tiled()
    df = features.extract(imgs)
    layers, parts, modes, status = chop.learn(df, chop.Params())
    r1 = layers[0]
    tile = (r1.y >= 32).astype(int) * 2 + (r1.x >= 32)
    key = r1.image * 4 + tile
    side = ((r1.x - (32 * (r1.x >= 32) + 4)) >= 12).astype(int)  # 0: the corner, 1: the T-junction
    n_tiles = len(np.unique(key))
    best = 0.0
    for r in layers[1:3]:  # layers 2 and 3
        sup = r.support.tocsr()
        for p in np.unique(r.part):
            tiles = set()
            for i in np.flatnonzero(r.part == p):  # test code: a loop is fine
                s = sup[i].indices
                k = np.unique(key[s])
                if len(k) == 1 and len(np.unique(side[s])) == 2:
                    tiles.add(int(k[0]))
            best = max(best, len(tiles) / n_tiles)
    # one part spans corner + T inside a single composite in a large share of all composites (measured: about
    # half; the rest go to variants that differ by which realisation max pooling kept)
    assert best >= 0.4


def test_inference_on_training_images_reproduces_learning(mnist_small, tmp_path):
    params = chop.Params(seed=7)
    layers, parts, modes, status = chop.learn(mnist_small, params)
    assert len(layers) >= 3
    vocab = inference.Vocabulary(parts.drop(columns="descriptor"), modes, params)
    out = inference.infer(mnist_small, vocab)
    for layer, r in enumerate(layers, start=1):
        want = chop.realisations_table(r, layer).to_pandas()
        got = out[out.layer == layer].reset_index(drop=True)
        assert len(got) == len(want)
        for c in ("image", "x", "y", "part", "label"):
            assert np.array_equal(got[c].to_numpy(), want[c].to_numpy()), (layer, c)
        assert [list(v) for v in got.children] == [list(v) for v in want.children]
    assert 105 not in set(out.image)  # the blank image has no realisations ...
    sub = inference.infer(mnist_small, vocab, image_ids=[100, 101, 105])  # ... and does not break a batch
    assert set(sub.image) <= {100, 101}


def test_vocabulary_round_trip_through_parquet(mnist_small, tmp_path):
    from dataclasses import asdict

    from pipeline.core.io import write_parquet

    params = chop.Params(seed=3)
    layers, parts, modes, _ = chop.learn(mnist_small, params)
    write_parquet(
        vocabulary.table(parts, vocabulary.PARTS_SCHEMA),
        tmp_path / "parts.parquet",
        metadata={"chop_params": asdict(params)},
    )
    write_parquet(vocabulary.table(modes, vocabulary.MODES_SCHEMA), tmp_path / "modes.parquet")
    vocab = inference.load_vocabulary(tmp_path)
    assert vocab.params == params
    out, edges = inference.infer(mnist_small, vocab, return_edges=True)
    assert out.layer.max() == len(layers) and len(edges) > 0
    want = pd.concat([chop.realisations_table(r, i + 1).to_pandas() for i, r in enumerate(layers)], ignore_index=True)
    for c in ("layer", "image", "x", "y", "part", "label"):
        assert np.array_equal(out[c].to_numpy(), want[c].to_numpy())  # float64 modes survive Parquet exactly
    proj = vocabulary.all_projections(vocab.parts, vocab.modes, params.theta, params.c0, params.downsampling)
    assert [len(proj[l]) for l in sorted(proj)] == parts.groupby("layer").size().tolist()


def test_no_edges_stops_with_a_message():
    one_each = pd.DataFrame({"image": [0, 1, 2], "x": [5, 5, 5], "y": [5, 5, 5], "part": [0, 1, 2]})
    layers, parts, modes, status = chop.learn(one_each, chop.Params())
    assert len(layers) == 1 and "no edges" in status[-1]["reason"]
    empty = one_each.iloc[:0]
    layers, parts, modes, status = chop.learn(empty, chop.Params())
    assert len(layers[0]) == 0 and "no edges" in status[-1]["reason"]


def test_or_grouping_shares_labels(mnist_small):
    params = chop.Params(or_grouping=True, or_threshold=0.5, max_layers=3)
    layers, parts, modes, _ = chop.learn(mnist_small, params)
    p2 = parts[parts.layer == 2]
    assert p2.label.nunique() < len(p2)  # a loose threshold groups some parts
    assert set(layers[1].label) <= set(p2.label)


def test_config_keys_are_learning_parameters():
    import yaml

    from pipeline.core.config import SCHEMA_PATH

    schema = yaml.safe_load(SCHEMA_PATH.read_text())["properties"]["chop"]["properties"]
    defaults = {k: v["default"] for k, v in schema.items() if k != "datasets"}
    assert chop.Params.from_dict(defaults) == chop.Params(seed=0)  # schema defaults = Section 3.4 defaults
    assert set(defaults) == set(chop.Params.__dataclass_fields__) - {"seed"}
