"""Seeded, stratified train / test draws (thesis Section 3.5's protocol: repeated random subsets of the
published splits), shared by the classification protocol, the small CNN's validation split and the OR ablation."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def stratified_subset(idx: np.ndarray, labels: np.ndarray, fraction: float, rng: np.random.Generator) -> np.ndarray:
    """A stratified random `fraction` of `idx` (at least one per class present), sorted."""
    if fraction >= 1.0:
        return np.sort(idx)
    keep = []
    for c in np.unique(labels[idx]):
        members = idx[labels[idx] == c]
        n = max(1, int(round(fraction * len(members))))
        keep.append(rng.choice(members, size=n, replace=False))
    return np.sort(np.concatenate(keep))


def seeded_splits(
    split: Sequence[str],
    labels: Sequence[int],
    repeats: int,
    train_fraction: float,
    test_fraction: float,
    seed: int,
) -> list[tuple[np.ndarray, np.ndarray]]:
    """`repeats` (train, test) row-index pairs: stratified draws inside the given train / test splits.

    Repeat r draws from `np.random.default_rng([seed, r])`, so a repeat does not depend on how many others run.
    """
    split = np.asarray(split)
    labels = np.asarray(labels)
    tr, te = np.flatnonzero(split == "train"), np.flatnonzero(split == "test")
    if len(tr) == 0 or len(te) == 0:
        raise ValueError("classification needs images in both the train and the test split")
    out = []
    for r in range(repeats):
        rng = np.random.default_rng([int(seed), r])
        out.append(
            (stratified_subset(tr, labels, train_fraction, rng), stratified_subset(te, labels, test_fraction, rng))
        )
    return out
