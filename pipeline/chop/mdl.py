"""Description lengths of graphs and the compression value of Eq. 3.4 (thesis Section 3.3.3).

SUBDUE's graph description length (Holder's `evaluate.c` in the SUBDUE sources), for a graph with V vertices, E
edges and L distinct labels (vertex labels and edge labels, counted separately):

    vertexBits = lg V + V lg L
    rowBits    = (V + 1) lg(B + 1) + sum_i lg C(V, k_i)     k_i = 1s in adjacency row i, B = max k_i
    edgeBits   = E (1 + lg L) + (K + 1) lg M                K = sum k_i, M = most edges between one vertex pair
    DL = vertexBits + rowBits + edgeBits

Eq. 3.4: value(S, G) = (DL(S) + DL(G | S)) / DL(G), lower is better, < 1 compresses.

`graph_dl` is exact for an explicit graph. For the data graph (10^5-10^6 vertices, tens of thousands of
candidates) `value` works on aggregate statistics: the m instances of a star S with n nodes are each replaced by
one new vertex with a new label (L + 1), their internal n - 1 edges disappear and external edges are re-attached,
so V' = V - m (n - 1), E' = E - m (n - 1); the adjacency-row term uses the mean row count K / V for every row
(`dl_aggregate`, exact when all rows have equal counts), applied identically to G and G | S so the ratio has no
bias from the approximation.
"""

from __future__ import annotations

import numpy as np
from scipy.special import gammaln

_LN2 = np.log(2.0)


def lg(x):
    """log2 with lg 0 = 0 (SUBDUE's convention for empty graphs)."""
    x = np.asarray(x, np.float64)
    return np.where(x > 0, np.log2(np.maximum(x, 1e-300)), 0.0)


def lg_choose(n, k):
    """lg C(n, k), real-valued k allowed (via the log-gamma function)."""
    n = np.asarray(n, np.float64)
    k = np.clip(np.asarray(k, np.float64), 0, n)
    return (gammaln(n + 1) - gammaln(k + 1) - gammaln(n - k + 1)) / _LN2


def dl_from_counts(v: int, e: int, n_labels: int, row_counts, max_multi: int = 1) -> float:
    """SUBDUE DL from V, E, L, the adjacency row counts k_i and M."""
    k = np.asarray(row_counts, np.float64)
    b = k.max() if len(k) else 0.0
    vertex = lg(v) + v * lg(n_labels)
    row = (v + 1) * lg(b + 1) + lg_choose(v, k).sum()
    edge = e * (1 + lg(n_labels)) + (k.sum() + 1) * lg(max_multi)
    return float(vertex + row + edge)


def graph_dl(vertex_labels, src, dst, edge_labels) -> float:
    """Exact SUBDUE description length of an explicit directed labelled graph."""
    vertex_labels = np.asarray(vertex_labels)
    src = np.asarray(src, np.int64)
    dst = np.asarray(dst, np.int64)
    v = len(vertex_labels)
    n_labels = len(np.unique(vertex_labels)) + len(np.unique(np.asarray(edge_labels)))
    if len(src):
        pair, multi = np.unique(src * max(v, 1) + dst, return_counts=True)
        k = np.bincount(pair // max(v, 1), minlength=v)
        m = int(multi.max())
    else:
        k, m = np.zeros(v), 1
    return dl_from_counts(v, len(src), n_labels, k, m)


def star_dl(n_nodes, n_labels_s):
    """DL of a star part S (Section 3.3.3): n nodes, n - 1 edges from the centre, L_S labels; vectorised."""
    n = np.asarray(n_nodes, np.float64)
    ls = np.asarray(n_labels_s, np.float64)
    vertex = lg(n) + n * lg(ls)
    row = (n + 1) * lg(n) + lg_choose(n, n - 1)  # B = n - 1: lg(B + 1) = lg n; other rows lg C(n, 0) = 0
    edge = (n - 1) * (1 + lg(ls))
    return vertex + row + edge


def dl_aggregate(v, e, n_labels, b):
    """SUBDUE DL of a graph with M = 1 whose rows all carry the mean count e / v (vectorised)."""
    v = np.asarray(v, np.float64)
    e = np.asarray(e, np.float64)
    kbar = np.where(v > 0, e / np.maximum(v, 1), 0.0)
    return lg(v) + v * lg(n_labels) + (v + 1) * lg(b + 1) + v * lg_choose(v, kbar) + e * (1 + lg(n_labels))


def value(m, n_nodes, n_labels_s, v: int, e: int, n_labels: int, b: int):
    """Eq. 3.4 for star candidates with m instances on a data graph (V, E, L, B); vectorised over candidates."""
    m = np.asarray(m, np.float64)
    n = np.asarray(n_nodes, np.float64)
    removed = np.minimum(m * (n - 1), max(v - 1, 0))
    dl_g = dl_aggregate(v, e, n_labels, b)
    dl_gs = dl_aggregate(v - removed, np.maximum(e - removed, 0), n_labels + 1, b)
    return (star_dl(n, n_labels_s) + dl_gs) / np.maximum(dl_g, 1e-300)
