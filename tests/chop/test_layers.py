"""Layer-wise learning, next layer and inference (pipeline/chop/layers.py, pipeline/chop/inference.py; Algorithms 1-2,
Sections 3.3.4-3.3.6)."""

import cv2
import numpy as np
import pandas as pd
import pyarrow as pa
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.chop import features, inference, layers, vocabulary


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
    pri = layers.pool_priority(seed, 2, a[:, 0], a[:, 1], a[:, 2], a[:, 3], a[:, 1])
    keep = layers.max_pool(a[:, 0], a[:, 1], a[:, 2], a[:, 3], pri)
    b = a[keep]
    assert len(np.unique(b, axis=0)) == len(b) == len(np.unique(a, axis=0))  # one per (image, label, cell)
    again = layers.max_pool(b[:, 0], b[:, 1], b[:, 2], b[:, 3], pri[keep])
    assert np.array_equal(b[again], b)  # idempotent (and already in canonical order)


def test_planted_composite_is_learned():
    imgs = tiled()
    df = features.extract(imgs)
    learned, parts, modes, status = layers.learn(df, layers.Params())
    r1 = learned[0]
    tile = (r1.y >= 32).astype(int) * 2 + (r1.x >= 32)
    key = r1.image * 4 + tile
    side = ((r1.x - (32 * (r1.x >= 32) + 4)) >= 12).astype(int)  # 0: the corner, 1: the T-junction
    n_tiles = len(np.unique(key))
    best = 0.0
    for r in learned[1:3]:  # layers 2 and 3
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
    """Learning and inference share `layers.next_layer`, so this checks their agreement on real digits, not
    either one against the thesis: tests/chop/test_inference.py has a hand-built vocabulary with known answers."""
    params = layers.Params(seed=7)
    learned, parts, modes, status = layers.learn(mnist_small, params)
    assert len(learned) >= 3
    vocab = vocabulary.Vocabulary(parts.drop(columns="descriptor"), modes, params)
    out = inference.infer(mnist_small, vocab)
    for layer, r in enumerate(learned, start=1):
        want = layers.realisations_table(r, layer).to_pandas()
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

    from pipeline.core.formats import write_parquet

    params = layers.Params(seed=3)
    learned, parts, modes, _ = layers.learn(mnist_small, params)
    write_parquet(
        vocabulary.table(parts, vocabulary.PARTS_SCHEMA),
        tmp_path / "parts.parquet",
        metadata={"chop_params": asdict(params)},
    )
    write_parquet(vocabulary.table(modes, vocabulary.MODES_SCHEMA), tmp_path / "modes.parquet")
    vocab = vocabulary.load_vocabulary(tmp_path)
    assert vocab.params == params
    out, edges = inference.infer(mnist_small, vocab, return_edges=True)
    assert out.layer.max() == len(learned) and len(edges) > 0
    want = pd.concat(
        [layers.realisations_table(r, i + 1).to_pandas() for i, r in enumerate(learned)], ignore_index=True
    )
    for c in ("layer", "image", "x", "y", "part", "label"):
        assert np.array_equal(out[c].to_numpy(), want[c].to_numpy())  # float64 modes survive Parquet exactly
    proj = vocabulary.all_projections(vocab.parts, vocab.modes, params.theta, params.c0, params.downsampling)
    assert [len(proj[l]) for l in sorted(proj)] == parts.groupby("layer").size().tolist()


def test_no_edges_stops_with_a_message():
    one_each = pd.DataFrame({"image": [0, 1, 2], "x": [5, 5, 5], "y": [5, 5, 5], "part": [0, 1, 2]})
    learned, parts, modes, status = layers.learn(one_each, layers.Params())
    assert len(learned) == 1 and "no edges" in status[-1]["reason"]
    empty = one_each.iloc[:0]
    learned, parts, modes, status = layers.learn(empty, layers.Params())
    assert len(learned[0]) == 0 and "no edges" in status[-1]["reason"]


def test_or_grouping_shares_labels(mnist_small):
    params = layers.Params(or_grouping=True, or_threshold=0.5, max_layers=3)
    learned, parts, modes, _ = layers.learn(mnist_small, params)
    p2 = parts[parts.layer == 2]
    assert p2.label.nunique() < len(p2)  # a loose threshold groups some parts
    assert set(learned[1].label) <= set(p2.label)


def test_mining_steps_assemble_into_the_vocabulary_learned_in_memory(mnist_small, tmp_path):
    """The per-layer outputs of the mine_layer jobs, through Parquet, then `vocabulary.assemble` (the vocabulary
    stage) give the Omega that `layers.learn` builds in one call."""
    from pipeline.chop import grouping
    from pipeline.core.formats import read_parquet, write_parquet

    params = layers.Params(seed=4, max_layers=4)
    stack, parts, modes, status = layers.learn(mnist_small, params)
    l1 = mnist_small.assign(split="train")
    r, proj, steps = layers.layer1_realisations(l1), grouping.layer1_projections(params.theta), []
    for layer in range(1, params.max_layers):  # what mine_layer does, one job per layer
        res = layers.learn_layer(r, layer, params, proj, np.random.default_rng([params.seed, layer]))
        nxt = res.next if res.next is not None else layers.next_layer(r, None, [], [], params, layer)
        files = {}
        for name, (data, schema) in vocabulary.layer_tables(res, nxt, layer).items():
            files[name] = write_parquet(data, tmp_path / f"{name}{layer}.parquet", schema)
        steps.append(files)
        if not res.status["continue"]:
            break
        r = layers.realisations_from_table(read_parquet(files["realisations"]), params.max_size, len(l1))
        proj = vocabulary.projections_from_frame(read_parquet(files["projections"]))
    omega = vocabulary.assemble(
        l1, *([read_parquet(f[k]) for f in steps] for k in ("parts", "modes", "realisations")), params.theta
    )
    assert set(omega) == {"parts", "modes", "realisations", "or_groups"}
    assert omega["parts"].equals(vocabulary.table(parts, vocabulary.PARTS_SCHEMA))
    assert omega["modes"].equals(vocabulary.table(modes, vocabulary.MODES_SCHEMA))
    want = pa.concat_tables([layers.realisations_table(s, i + 1) for i, s in enumerate(stack)])
    got, want = omega["realisations"], want.cast(vocabulary.REALISATIONS_SCHEMA)
    assert got.schema == want.schema and got.drop_columns(["x_img", "y_img"]).equals(
        want.drop_columns(["x_img", "y_img"])
    )
    for c in ("x_img", "y_img"):  # a job reads float32 positions back, memory keeps float64: equal to rounding
        np.testing.assert_allclose(got.column(c).to_numpy(), want.column(c).to_numpy(), rtol=1e-6)
    assert omega["or_groups"].num_rows == (parts.layer > 1).sum()
    lines = vocabulary.summary("digits", omega["parts"], status, params)
    assert lines[0] == "# CHOP vocabulary of digits" and lines[-1] == f"Stopped: {status[-1]['reason']}"
    assert sum(line.startswith("| ") and line[2].isdigit() for line in lines) == len(stack)


def test_layer1_tables_carry_every_image():
    imgs = np.zeros((3, 20, 24), np.uint8)
    imgs[0, 5:15, 5:15] = 255
    imgs[2, 2:8, 10:20] = 255
    meta = pd.DataFrame({"id": [7, 8, 9], "split": ["train", "test", "train"], "label": [1, 0, 1]})
    meta = meta.assign(height=20, width=24)
    feats, index = vocabulary.layer1_tables(meta, imgs, layers.Params(threshold=0.2))
    pd.testing.assert_frame_equal(
        feats.drop(columns="split"), features.extract(imgs, np.array([7, 8, 9]), threshold=0.2)
    )
    assert feats.columns[1] == "split" and (feats.split == feats.image.map({7: "train", 9: "train"})).all()
    assert index.image.tolist() == [7, 8, 9] and index.n_features.tolist()[1] == 0  # the blank image is kept
    assert index.n_features.sum() == len(feats) and index.columns.tolist() == vocabulary.IMAGES_SCHEMA.names
