"""Pairwise spatial statistics and edge labels (thesis Section 3.3.2, Eq. 3.2).

For every (centre label i, peripheral label j) pair the relative positions X_ij are integer offsets in
[-rad, rad]^2, so each X_ij is held as a weighted (2 rad + 1)^2 histogram (at most 225 cells for rad = 7), and all
pairs are clustered at once (arrays of shape pairs x cells x clusters): a weighted k-means initialisation with
c0 clusters, then Minimum Conditional Entropy Clustering (Li, Zhang & Jiang 2004): p(C | x) is a Parzen-window
estimate over neighbouring cells, and every cell moves to the label most common among its Parzen neighbours while
that lowers H(C | x) (Eq. 3.2; Shannon for alpha = 1, Havrda-Charvat of order alpha otherwise). Clusters can
empty out, so c <= c0. A 2D Gaussian per final cluster is a mode of M^l; an edge's label is the mode with the
smallest Mahalanobis distance to its offset.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

MODE_COLUMNS = ["layer", "centre", "node", "mode", "mu_x", "mu_y", "cov_xx", "cov_xy", "cov_yy", "weight"]
_QUANT_VAR = 1.0 / 12.0  # variance of the integer quantisation of an offset: keeps one-cell clusters regular


def histograms(centre: np.ndarray, node: np.ndarray, dx: np.ndarray, dy: np.ndarray, rad: int):
    """Weighted offset histograms per (centre, node) pair: (pairs (P, 2) int64, W (P, S*S) float64)."""
    s = 2 * rad + 1
    key = np.asarray(centre, np.int64) * (1 << 31) + np.asarray(node, np.int64)
    pairs_key, pidx = np.unique(key, return_inverse=True)
    cell = (np.asarray(dy, np.int64) + rad) * s + (np.asarray(dx, np.int64) + rad)
    w = np.bincount(pidx * (s * s) + cell, minlength=len(pairs_key) * s * s).reshape(len(pairs_key), s * s)
    pairs = np.column_stack([pairs_key >> 31, pairs_key & ((1 << 31) - 1)])
    return pairs, w.astype(np.float64)


def _cell_xy(rad: int) -> np.ndarray:
    s = 2 * rad + 1
    yy, xx = np.divmod(np.arange(s * s), s)
    return np.column_stack([xx - rad, yy - rad]).astype(np.float64)


def _entropy(p: np.ndarray, alpha: float) -> np.ndarray:
    """Conditional entropy term per cell of Eq. 3.2 (last axis = clusters)."""
    if alpha == 1.0:
        with np.errstate(divide="ignore", invalid="ignore"):
            return -np.where(p > 0, p * np.log(p), 0.0).sum(-1)
    return (1.0 - (p**alpha).sum(-1)) / (alpha - 1.0)


def kmeans_init(w: np.ndarray, xy: np.ndarray, c0: int, rng: np.random.Generator, iters: int = 30) -> np.ndarray:
    """Weighted k-means on every pair's histogram at once (k-means++ seeding, Lloyd iterations).
    Returns labels (P, cells), -1 on empty cells. k per pair = min(c0, occupied cells, max(1, n // 4))."""
    p, ncell = w.shape
    occupied = w > 0
    n = w.sum(1)
    k = np.minimum(np.minimum(c0, occupied.sum(1)), np.maximum(1, (n // 4).astype(int)))
    d2cell = ((xy[:, None, :] - xy[None, :, :]) ** 2).sum(-1)  # (cells, cells)
    cent = np.zeros((p, c0), np.int64)  # centroid seeds as cell indices
    dmin = np.full((p, ncell), np.inf)
    for j in range(c0):  # k-means++ seeding, vectorised over pairs
        prob = w * (np.where(np.isinf(dmin), 1.0, dmin) if j else 1.0)
        prob = prob / np.maximum(prob.sum(1, keepdims=True), 1e-300)
        u = rng.random(p)[:, None]
        pick = np.minimum((np.cumsum(prob, 1) < u).sum(1), ncell - 1)
        cent[:, j] = pick
        dmin = np.minimum(dmin, d2cell[pick])
    mu = xy[cent]  # (P, c0, 2)
    valid = np.arange(c0)[None, :] < k[:, None]
    labels = np.full((p, ncell), -1)
    for _ in range(iters):
        d = ((xy[None, :, None, :] - mu[:, None, :, :]) ** 2).sum(-1)  # (P, cells, c0)
        d[~np.broadcast_to(valid[:, None, :], d.shape)] = np.inf
        new = np.where(occupied, d.argmin(-1), -1)
        if np.array_equal(new, labels):
            break
        labels = new
        oh = (labels[..., None] == np.arange(c0)) * w[..., None]  # (P, cells, c0)
        mass = oh.sum(1)
        valid = valid & (mass > 0)  # an emptied cluster is dropped
        mu = np.einsum("pck,cd->pkd", oh, xy) / np.maximum(mass, 1e-300)[..., None]
    return labels


def mcec(
    w: np.ndarray,
    rad: int,
    c0: int = 10,
    alpha: float = 1.0,
    bandwidth: float = 1.5,
    rng: np.random.Generator | None = None,
    max_iter: int = 50,
) -> np.ndarray:
    """Minimum Conditional Entropy Clustering (Eq. 3.2) of every pair's histogram at once.

    w: (P, cells) weights. Returns labels (P, cells) compacted to 0..c-1 per pair (-1 on empty cells),
    ordered by cluster weight (mode 0 is the most frequent)."""
    rng = rng or np.random.default_rng(0)
    xy = _cell_xy(rad)
    p, ncell = w.shape
    if p == 0:
        return np.zeros((0, ncell), np.int64)
    labels = kmeans_init(w, xy, c0, rng)
    occupied = w > 0
    d2 = ((xy[:, None, :] - xy[None, :, :]) ** 2).sum(-1)
    kern = np.where(d2 <= (3 * bandwidth) ** 2, np.exp(-d2 / (2 * bandwidth**2)), 0.0)  # Parzen window

    def parzen(lab):
        oh = (lab[..., None] == np.arange(c0)) * w[..., None]  # (P, cells, c0)
        nb = np.matmul(kern, oh)  # (cells, cells) @ (P, cells, c0): BLAS, all pairs at once
        return nb / np.maximum(nb.sum(-1, keepdims=True), 1e-300)

    def cond_entropy(post):
        return (w * _entropy(post, alpha)).sum(1) / np.maximum(w.sum(1), 1e-300)

    post = parzen(labels)
    h = cond_entropy(post)
    active = np.ones(p, bool)
    for _ in range(max_iter):
        if not active.any():
            break
        cand = np.where(occupied, post.argmax(-1), -1)
        changed = (cand != labels).any(1) & active
        if not changed.any():
            break
        trial = np.where(changed[:, None], cand, labels)
        post_t = parzen(trial)
        h_t = cond_entropy(post_t)
        better = changed & (h_t < h - 1e-12)
        labels = np.where(better[:, None], trial, labels)
        post = np.where(better[:, None, None], post_t, post)
        h = np.where(better, h_t, h)
        active = better
    # compact: cluster ids ranked by weight
    mass = np.stack([(w * (labels == k)).sum(1) for k in range(c0)], 1)  # c0 columns, not a node loop
    order = np.argsort(-mass, axis=1, kind="stable")
    rank = np.empty_like(order)
    np.put_along_axis(rank, order, np.arange(c0)[None, :].repeat(p, 0), 1)
    return np.where(labels >= 0, np.take_along_axis(rank, np.maximum(labels, 0), 1), -1)


def fit_modes(pairs: np.ndarray, w: np.ndarray, labels: np.ndarray, rad: int, layer: int) -> pd.DataFrame:
    """One 2D Gaussian (weighted mean, covariance + quantisation variance) per final cluster: the modes M^l."""
    xy = _cell_xy(rad)
    pi, ci = np.nonzero(labels >= 0)
    lab = labels[pi, ci]
    key = pi * 64 + lab
    ukey, inv = np.unique(key, return_inverse=True)
    wt = w[pi, ci]
    m = np.bincount(inv, wt)
    mx = np.bincount(inv, wt * xy[ci, 0]) / m
    my = np.bincount(inv, wt * xy[ci, 1]) / m
    ddx, ddy = xy[ci, 0] - mx[inv], xy[ci, 1] - my[inv]
    cxx = np.bincount(inv, wt * ddx * ddx) / m + _QUANT_VAR
    cyy = np.bincount(inv, wt * ddy * ddy) / m + _QUANT_VAR
    cxy = np.bincount(inv, wt * ddx * ddy) / m
    pid = ukey // 64
    return pd.DataFrame(
        {
            "layer": np.full(len(ukey), layer, np.int32),
            "centre": pairs[pid, 0].astype(np.int32),
            "node": pairs[pid, 1].astype(np.int32),
            "mode": (ukey % 64).astype(np.int32),
            "mu_x": mx,
            "mu_y": my,
            "cov_xx": cxx,
            "cov_xy": cxy,
            "cov_yy": cyy,
            "weight": m.round().astype(np.int64),
        }
    )


@dataclass
class ModeTable:
    """Edge-label lookup built from a modes table (one layer): label per (pair, offset cell) by argmin
    Mahalanobis distance (Section 3.3.2). Learning and inference both label edges through this class, so
    they agree exactly."""

    keys: np.ndarray  # sorted centre << 31 | node
    table: np.ndarray  # (pairs, cells) int16
    rad: int

    @classmethod
    def from_modes(cls, modes: pd.DataFrame, rad: int) -> ModeTable:
        xy = _cell_xy(rad)
        key = modes["centre"].to_numpy(np.int64) * (1 << 31) + modes["node"].to_numpy(np.int64)
        ukeys, inv = np.unique(key, return_inverse=True)
        cxx, cxy, cyy = (modes[c].to_numpy(np.float64) for c in ("cov_xx", "cov_xy", "cov_yy"))
        det = cxx * cyy - cxy**2
        ixx, ixy, iyy = cyy / det, -cxy / det, cxx / det
        dx = xy[:, 0][None, :] - modes["mu_x"].to_numpy()[:, None]  # (modes, cells)
        dy = xy[:, 1][None, :] - modes["mu_y"].to_numpy()[:, None]
        dist = ixx[:, None] * dx * dx + 2 * ixy[:, None] * dx * dy + iyy[:, None] * dy * dy
        full = np.full((len(ukeys), 16, len(xy)), np.inf)  # at most 16 modes per pair (c0 <= 16)
        full[inv, modes["mode"].to_numpy()] = dist
        table = full.argmin(1).astype(np.int16)
        return cls(ukeys, table, rad)

    def label(self, centre: np.ndarray, node: np.ndarray, dx: np.ndarray, dy: np.ndarray) -> np.ndarray:
        """Edge labels (int32; -1 where the (centre, node) pair has no modes or the offset is outside rad)."""
        s = 2 * self.rad + 1
        key = np.asarray(centre, np.int64) * (1 << 31) + np.asarray(node, np.int64)
        if len(self.keys) == 0:
            return np.full(len(key), -1, np.int32)
        pos = np.minimum(np.searchsorted(self.keys, key), len(self.keys) - 1)
        found = self.keys[pos] == key
        dx = np.asarray(dx, np.int64)
        dy = np.asarray(dy, np.int64)
        inside = (np.abs(dx) <= self.rad) & (np.abs(dy) <= self.rad)
        cell = np.clip((dy + self.rad) * s + (dx + self.rad), 0, s * s - 1)
        out = self.table[pos, cell].astype(np.int32)
        return np.where(found & inside, out, -1)


def learn_modes(
    centre,
    node,
    dx,
    dy,
    rad: int,
    layer: int,
    c0: int = 10,
    alpha: float = 1.0,
    bandwidth: float = 1.5,
    rng: np.random.Generator | None = None,
) -> pd.DataFrame:
    """Section 3.3.2 end to end: histograms of X_ij for all pairs, MCEC, one Gaussian per cluster."""
    if c0 > 16:
        raise ValueError("c0 must be <= 16")
    pairs, w = histograms(centre, node, dx, dy, rad)
    labels = mcec(w, rad, c0=c0, alpha=alpha, bandwidth=bandwidth, rng=rng)
    return fit_modes(pairs, w, labels, rad, layer)


def edge_labels(modes_of_layer: pd.DataFrame, centre_lab, node_lab, dx, dy, rad: int) -> np.ndarray:
    """Convenience: edge labels from one layer's modes (builds the ModeTable)."""
    return ModeTable.from_modes(modes_of_layer, rad).label(centre_lab, node_lab, dx, dy)
