"""Synthetic GraspData whose label follows a known rule, for the evaluative networks' learnability tests and
benchmarks (no simulation needed)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from pipeline.grasping.evaluative.dataset import GRASP_DIM, GraspData


def synthetic_grasp_data(
    n_views: int = 32, grasps_per_view: int = 8, size: int = 64, seed: int = 0, n_classes: int = 2
) -> GraspData:
    """A GraspData whose label is a simple function of image and grasp: success iff (bright view) XOR (h_0 > 0).

    Views are noise around a dark or bright level (the view's class is its brightness, for pretraining); the
    label needs both pathways, and is balanced (weights all 1).
    """
    rng = np.random.default_rng(seed)
    bright = rng.permutation(np.arange(n_views) % 2).astype(bool)
    level = np.where(bright, 180.0, 70.0)[:, None, None, None]
    images = np.clip(level + rng.normal(0, 25, (n_views, size, size, 3)), 0, 255).astype(np.uint8)
    view_index = np.repeat(np.arange(n_views), grasps_per_view)
    grasp = rng.normal(0, 0.3, (len(view_index), GRASP_DIM)).astype(np.float32)  # nuisance dimensions
    grasp[:, 0] = rng.choice([-1.0, 1.0], len(view_index)) * rng.uniform(0.5, 2.0, len(view_index))
    label = (bright[view_index] ^ (grasp[:, 0] > 0)).astype(np.int64)
    rows = pd.DataFrame({"scene_id": view_index // 4, "view": view_index})
    return GraspData(
        images=images,
        view_class=(bright.astype(np.int64) if n_classes == 2 else rng.integers(0, n_classes, n_views)),
        view_index=view_index.astype(np.int64),
        grasp=grasp,
        label=label,
        weight=np.ones(len(label), np.float32),
        rows=rows,
    )
