"""The OR-node ablation (thesis Section 3.4.4): classification from the top-level nodes, OR grouping off vs on.

A vocabulary is learned (Algorithm 1, in memory) on a stratified sample of the training images twice, without and
with OR grouping (Section 3.3.5), everything else equal; both are inferred (Algorithm 2) on the sampled training and
test images, and every test image takes the class of its top-level nodes (`top_node_scores`).
The table has one row per (grouping, k) with the top-k accuracy and the vocabulary's size. The thesis ran it on
20 object classes (24.9 -> 29.5 top-1, 60.7 -> 72.1 top-5); here on the object silhouettes when they are used,
on the animals until then.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping, Sequence

import numpy as np
import pandas as pd

from pipeline.chop import features, inference, vocabulary
from pipeline.chop.layers import Params
from pipeline.experiments.splits import stratified_subset

SPLITS = ("train", "test")


def title(source: str) -> str:
    """The heading of the Markdown view, with the thesis's numbers to compare against."""
    return (
        f"OR-node grouping ablation on {source} (Section 3.4.4; thesis: 24.9 -> 29.5 top-1, "
        "60.7 -> 72.1 top-5 on 20 object classes)"
    )


def pick_images(meta: pd.DataFrame, train_images: int, test_images: int, rng: np.random.Generator) -> dict:
    """Stratified samples of about `train_images` training and `test_images` test rows (all of a split that
    has fewer), drawn from `rng` in that order: {"train": row indices, "test": row indices}, sorted."""
    labels = meta.label.to_numpy()
    picks = {}
    for split, n in zip(SPLITS, (train_images, test_images)):
        idx = np.flatnonzero(meta.split == split)
        picks[split] = stratified_subset(idx, labels, min(1.0, n / len(idx)), rng)
    return picks


def top_node_scores(
    train_real: pd.DataFrame,
    train_labels: Mapping[int, int],
    test_real: pd.DataFrame,
    test_ids: Sequence[int],
    n_classes: int,
    node: str = "part",
    layers: str = "top",
) -> np.ndarray:
    """Section 3.4.4's classifier: an image takes the class of its top-level nodes.

    Each (layer, node) gets P(class | node) from the training images it was realised in (Laplace-smoothed); a test
    image's class scores are the summed P(class | node) of its realisations at the highest layer it reaches (an image
    that reaches no layer above 1 scores with layer 1), plus the class prior as a tie-break. Returns
    (len(test_ids), n_classes); rank columns for top-k. node: "part" (each AND part) or "label" (its OR node, the
    label the next layer sees; the same as part without grouping); layers: "top" or "all" (every layer above 1,
    and layer 1 for an image that reaches no higher).
    """
    if node not in ("part", "label") or layers not in ("top", "all"):
        raise ValueError(f"node must be 'part' or 'label' and layers 'top' or 'all', not {node!r}, {layers!r}")
    tr = train_real.assign(cls=train_real.image.map(train_labels))
    tr = tr.dropna(subset=["cls"])
    counts = tr.groupby(["layer", node, "cls"]).size().unstack("cls", fill_value=0)
    counts = counts.reindex(columns=range(n_classes), fill_value=0)
    p = (counts + 1.0).div(counts.sum(axis=1) + n_classes, axis=0)
    prior = np.bincount(np.fromiter(train_labels.values(), int), minlength=n_classes) / max(len(train_labels), 1)
    test_ids = np.asarray(test_ids, dtype=np.int64)
    row_of = pd.Series(np.arange(len(test_ids)), index=test_ids)
    te = test_real[test_real.image.isin(test_ids)]
    top = te.groupby("image").layer.transform("max")
    te = te[(te.layer == top) | ((te.layer > 1) & (layers == "all"))]
    keys = pd.MultiIndex.from_arrays([te.layer, te[node]])
    probs = p.reindex(keys).fillna(1.0 / n_classes).to_numpy()
    scores = np.zeros((len(test_ids), n_classes))
    np.add.at(scores, row_of[te.image.to_numpy()].to_numpy(), probs)
    return scores + 1e-6 * prior


def top_k_accuracy(scores: np.ndarray, labels: Sequence[int], k: int) -> float:
    """Share of rows whose true label is among the k highest scores."""
    labels = np.asarray(labels)
    top = np.argsort(-scores, axis=1, kind="stable")[:, :k]
    return float(np.mean((top == labels[:, None]).any(axis=1)))


def run(
    meta: pd.DataFrame,
    images: np.ndarray,
    picks: dict,
    base: Params,
    top: Sequence[int],
    source: str,
    log: Callable[[str], None] | None = None,
) -> pd.DataFrame:
    """Learn, infer and score with OR grouping off, then on (`base` otherwise unchanged); one row per
    (or_grouping, top_k): source, or_grouping, top_k, accuracy, layers, parts, labels, n_train, n_test.

    `picks` from `pick_images`; image ids are row indices of `meta`, labels its `label` column."""
    labels = meta.label.to_numpy()
    rows = []
    for grouping in (False, True):
        params = dataclasses.replace(base, or_grouping=grouping)
        parts, vocab, _ = vocabulary.learn_vocabulary(images[picks["train"]], params)
        real = {s: inference.infer(features.extract_with(images[i], i, params), vocab) for s, i in picks.items()}
        scores = top_node_scores(
            real["train"],
            dict(zip(picks["train"], labels[picks["train"]])),
            real["test"],
            picks["test"],
            int(labels.max()) + 1,
        )
        n_labels = parts.groupby("layer").label.nunique()
        for k in top:
            acc = top_k_accuracy(scores, labels[picks["test"]], k)
            rows.append(
                dict(
                    source=source,
                    or_grouping=grouping,
                    top_k=k,
                    accuracy=acc,
                    layers=int(parts.layer.max()),
                    parts=len(parts),
                    labels=int(n_labels.sum()),
                    n_train=len(picks["train"]),
                    n_test=len(picks["test"]),
                )
            )
            if log:
                log(f"OR grouping {grouping}: top-{k} {acc:.4f} ({len(parts)} parts, {n_labels.sum()} labels)")
    return pd.DataFrame(rows)
