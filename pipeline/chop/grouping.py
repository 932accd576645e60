"""OR nodes: grouping parts by appearance (thesis Section 3.3.5, Figures 3.8 and 3.9).

Each part is projected to layer 1 by its mean spatial parameters (the centre child at the origin, every peripheral
child at the mean mu of its mode, recursively; one layer-l unit is (1/downsampling)^(l-1) pixels), giving a mean
shape as oriented layer-1 points. Its shape context (8 angular x 5 radial bins, log-spaced radii, centred at the
points' centre of gravity, normalised) is the descriptor; SciPy agglomerative clustering (average linkage,
Euclidean) with a distance threshold groups parts, and a group shares one label.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy.cluster.hierarchy import fcluster, linkage

MAX_POINTS = 400  # a projection keeps at most this many layer-1 points (evenly subsampled)


def layer1_projections(theta: int) -> dict[int, np.ndarray]:
    """Layer-1 labels project to one point: (x, y, orientation part)."""
    return {i: np.array([[0.0, 0.0, i]]) for i in range(theta)}


def project_parts(
    parts: list[tuple[int, tuple]], prev: dict[int, np.ndarray], modes: pd.DataFrame, n_edge: int, scale: float
) -> list[np.ndarray]:
    """Mean-shape projections of new parts (centre label, pair ids q = node * n_edge + edge), given the previous
    layer's label projections `prev` and its modes; `scale` = pixels per previous-layer unit."""
    mu = {(int(r.centre), int(r.node), int(r.mode)): (r.mu_x, r.mu_y) for r in modes.itertuples(index=False)}
    out = []
    for c, pairs in parts:  # loop over parts (tens to hundreds), not realisations
        pts = [prev[c]]
        for q in pairs:
            n, e = divmod(int(q), n_edge)
            mx, my = mu.get((c, n, e), (0.0, 0.0))
            p = prev[n].copy()
            p[:, 0] += mx * scale
            p[:, 1] += my * scale
            pts.append(p)
        pts = np.concatenate(pts)
        if len(pts) > MAX_POINTS:
            pts = pts[np.linspace(0, len(pts) - 1, MAX_POINTS).astype(int)]
        out.append(pts)
    return out


def shape_context(points: np.ndarray, n_angle: int = 8, n_radius: int = 5) -> np.ndarray:
    """8 x 5 shape-context histogram of a point set around its centre of gravity (Figure 3.9), sums to 1."""
    xy = points[:, :2] - points[:, :2].mean(0)
    r = np.hypot(xy[:, 0], xy[:, 1])
    rmax = max(r.max(), 1e-9)
    edges = np.logspace(np.log10(0.125), 0, n_radius + 1)[1:] * rmax  # log-polar radii up to the farthest point
    rb = np.minimum(np.searchsorted(edges, r, side="left"), n_radius - 1)
    ab = ((np.arctan2(xy[:, 1], xy[:, 0]) + np.pi) / (2 * np.pi) * n_angle).astype(int) % n_angle
    h = np.bincount(ab * n_radius + rb, minlength=n_angle * n_radius).astype(np.float64)
    return h / h.sum()


def group(descriptors: np.ndarray, threshold: float) -> np.ndarray:
    """Agglomerative clustering of descriptors; labels 0..G-1 numbered by first member (best part first)."""
    n = len(descriptors)
    if n <= 1:
        return np.zeros(n, np.int64)
    raw = fcluster(linkage(descriptors, method="average", metric="euclidean"), t=threshold, criterion="distance")
    _, first = np.unique(raw, return_index=True)
    order = np.argsort(first)
    relabel = np.empty(len(first), np.int64)
    relabel[order] = np.arange(len(first))
    return relabel[np.unique(raw, return_inverse=True)[1]]
