"""Interval estimates every stage reports beside a success rate; the within-scene AUC (a ranking's quality inside
each scene, what top-1 depends on)."""

from __future__ import annotations

import numpy as np
import pandas as pd
from statsmodels.stats.proportion import proportion_confint


def wilson(successes: int, n: int, alpha: float = 0.05) -> tuple[float, float]:
    """The Wilson score interval of successes / n at level 1 - alpha (statsmodels); NaN, NaN for n = 0."""
    if n == 0:
        return float("nan"), float("nan")
    lo, hi = proportion_confint(int(successes), int(n), alpha=alpha, method="wilson")
    return float(lo), float(hi)


def scene_auc(scene: np.ndarray, label: np.ndarray, score: np.ndarray) -> pd.DataFrame:
    """Per scene: AUC of `score` for `label` (the Mann-Whitney form, ties counted one half, which is what
    sklearn's roc_auc_score gives), positives, negatives; NaN AUC where a scene has one outcome only."""
    d = pd.DataFrame({"scene_id": scene, "label": np.asarray(label).astype(int), "score": np.asarray(score, float)})
    d["r"] = d.groupby("scene_id")["score"].rank(method="average")
    d["r_pos"] = d["r"] * d["label"]
    g = d.groupby("scene_id", sort=True).agg(pos=("label", "sum"), n=("label", "size"), rsum=("r_pos", "sum"))
    g["neg"] = g["n"] - g["pos"]
    both = (g["pos"] > 0) & (g["neg"] > 0)
    auc = (g["rsum"] - g["pos"] * (g["pos"] + 1) / 2) / (g["pos"] * g["neg"]).where(both)
    return g.assign(auc=auc.where(both))[["pos", "neg", "auc"]].reset_index()


def mean_scene_auc(scene: np.ndarray, label: np.ndarray, score: np.ndarray) -> float:
    """The mean of `scene_auc` over the scenes with both outcomes; NaN when there is none."""
    a = scene_auc(scene, label, score)["auc"].dropna()
    return float(a.mean()) if len(a) else float("nan")
