"""The OR-node ablation of Section 3.4.4 (pipeline/experiments/or_ablation.py): sampling, the top-node
classifier, both vocabularies, table."""

import numpy as np
import pandas as pd
import pytest

from pipeline.chop.layers import Params
from pipeline.experiments import or_ablation


def silhouettes(n: int, seed: int = 0) -> tuple[pd.DataFrame, np.ndarray]:
    """Three classes (rectangles, L-shapes, triangles) of jittered silhouettes, alternating train / test."""
    import cv2

    rng = np.random.default_rng(seed)
    out = np.zeros((n, 28, 28), np.uint8)
    for i in range(n):
        x0, y0 = rng.integers(3, 9, size=2)
        w, h = rng.integers(10, 16, size=2)
        if i % 3 == 0:
            out[i, y0 : y0 + h, x0 : x0 + w] = 255
        elif i % 3 == 1:
            out[i, y0 : y0 + h, x0 : x0 + 5] = 255
            out[i, y0 + h - 5 : y0 + h, x0 : x0 + w] = 255
        else:
            cv2.fillPoly(out[i], [np.array([[x0, y0 + h], [x0 + w, y0 + h], [x0 + w // 2, y0]], np.int32)], 255)
    meta = pd.DataFrame({"label": np.arange(n) % 3, "split": np.where((np.arange(n) // 3) % 2 == 0, "train", "test")})
    return meta, out


def test_pick_images_is_stratified_seeded_and_inside_each_split():
    meta, _ = silhouettes(60)
    picks = or_ablation.pick_images(meta, 12, 6, np.random.default_rng(0))
    assert list(picks) == ["train", "test"]
    for split, n in (("train", 12), ("test", 6)):
        rows = picks[split]
        assert (meta.split[rows] == split).all() and list(rows) == sorted(rows)
        assert np.bincount(meta.label[rows]).tolist() == [n // 3] * 3
    again = or_ablation.pick_images(meta, 12, 6, np.random.default_rng(0))
    assert all(np.array_equal(picks[s], again[s]) for s in picks)
    everything = or_ablation.pick_images(meta, 1000, 1000, np.random.default_rng(0))
    assert len(everything["train"]) == len(everything["test"]) == 30


def test_run_learns_with_and_without_or_grouping():
    meta, images = silhouettes(48)
    picks = or_ablation.pick_images(meta, 24, 24, np.random.default_rng(1))
    base = Params(beam=20, max_size=3, num_best=20, max_layers=3, or_threshold=10.0, seed=3)  # groups every part
    logged = []
    df = or_ablation.run(meta, images, picks, base, [1, 3], "toy", logged.append)
    assert df.columns.tolist() == [
        "source", "or_grouping", "top_k", "accuracy", "layers", "parts", "labels", "n_train", "n_test"
    ]  # fmt: skip
    assert df.or_grouping.tolist() == [False, False, True, True] and df.top_k.tolist() == [1, 3, 1, 3]
    assert (df.n_train == 24).all() and (df.n_test == 24).all() and (df.source == "toy").all() and len(logged) == 4
    off, on = df[~df.or_grouping], df[df.or_grouping]
    assert (off.labels == off.parts).all()  # without OR nodes every part is its own label
    assert (on.labels < on.parts).all()  # a loose threshold puts parts together
    for acc in (off.accuracy.to_numpy(), on.accuracy.to_numpy()):
        assert 0 <= acc[0] <= 1 and acc[1] == 1.0  # top-3 of three classes always holds the true one
    # A beam and selection of 20 learn the three classes by a wide margin on every seed measured (top-1 without OR
    # nodes, seeds 0-4: 0.96, 1, 1, 1, 1; a beam of 10 gave 0.33-0.67, at chance for seed 0)
    assert off.accuracy.iloc[0] >= 0.8, off.accuracy.tolist()
    pd.testing.assert_frame_equal(df, or_ablation.run(meta, images, picks, base, [1, 3], "toy"))
    # the score comes from what was learned: trained with every training label moved to the next class, the run
    # without OR nodes names the wrong class
    rotated = meta.copy()
    tr = picks["train"]
    rotated.loc[tr, "label"] = (rotated.loc[tr, "label"] + 1) % 3
    wrong = or_ablation.run(rotated, images, picks, base, [1], "toy")
    assert wrong.accuracy.iloc[0] < 1 / 3, wrong.accuracy.tolist()  # measured, seeds 0-4: 0.04 at most
    assert "Section 3.4.4" in or_ablation.title("toy")


def test_top_node_scores_and_top_k():
    # part 0 at layer 2 only in class-0 images, part 1 only in class-1 images
    train = pd.DataFrame({"image": [1, 2, 3, 1, 2, 3], "layer": [2, 2, 2, 1, 1, 1], "part": [0, 0, 1, 5, 5, 5]})
    labels = {1: 0, 2: 0, 3: 1}
    test = pd.DataFrame({"image": [10, 11, 11, 12], "layer": [2, 2, 1, 1], "part": [1, 0, 5, 5]})
    s = or_ablation.top_node_scores(train, labels, test, [10, 11, 12], n_classes=3)
    assert s.shape == (3, 3)
    assert s[0].argmax() == 1 and s[1].argmax() == 0
    assert s[2].argmax() == 0  # only layer 1 reached: part 5 seen twice in class 0, once in class 1
    assert or_ablation.top_k_accuracy(s, [1, 0, 1], 1) == pytest.approx(2 / 3)
    assert or_ablation.top_k_accuracy(s, [1, 0, 1], 3) == 1.0


def test_top_node_scores_by_or_label_and_over_all_layers():
    cols = ["image", "layer", "part", "label"]
    # training: parts 0 and 1 share OR label 0; only part 0 is seen, in class-1 images; layer 3 part 5 in both
    train = pd.DataFrame([[0, 2, 0, 0], [1, 2, 0, 0], [2, 2, 7, 7], [0, 3, 5, 5], [2, 3, 5, 5]], columns=cols)
    labels = {0: 1, 1: 1, 2: 0}
    test = pd.DataFrame([[10, 2, 1, 0], [11, 2, 0, 0], [11, 3, 5, 5]], columns=cols)
    by_part = or_ablation.top_node_scores(train, labels, test, [10, 11], 2)
    by_label = or_ablation.top_node_scores(train, labels, test, [10, 11], 2, node="label")
    assert by_part[0, 1] - by_part[0, 0] < 1e-3, "an unseen part scores uniformly: only the prior separates"
    assert by_label[0, 1] > by_label[0, 0] + 0.1, "its OR node was seen in class 1"
    top = or_ablation.top_node_scores(train, labels, test, [10, 11], 2)
    every = or_ablation.top_node_scores(train, labels, test, [10, 11], 2, layers="all")
    assert abs(top[1, 1] - top[1, 0]) < 1e-3, "image 11's top layer (part 5) is in both classes"
    assert every[1, 1] > every[1, 0] + 0.1, "its layer-2 part 0 says class 1"
    with pytest.raises(ValueError, match="node"):
        or_ablation.top_node_scores(train, labels, test, [10], 2, node="group")
