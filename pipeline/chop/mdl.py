"""Description lengths of graphs and the compression value of Eq. 3.4 (thesis Section 3.3.3).

SUBDUE's graph description length (Holder's `evaluate.c` in the SUBDUE sources), for a graph with V vertices, E
edges and L distinct labels (vertex labels and edge labels, counted separately):

    vertexBits = lg V + V lg L
    rowBits    = (V + 1) lg(B + 1) + sum_i lg C(V, k_i)     k_i = 1s in adjacency row i, B = max k_i
    edgeBits   = E (1 + lg L) + (K + 1) lg M                K = sum k_i, M = most edges between one vertex pair
    DL = vertexBits + rowBits + edgeBits

Eq. 3.4: value(S, G) = (DL(S) + DL(G | S)) / DL(G), lower is better, < 1 compresses.

Exact (`exact_value`, small graphs): SUBDUE's compression (`compress.c`, `evaluate.c`). Each of a set of
non-overlapping instances (`greedy_disjoint`, SUBDUE's rule when overlap is off) becomes one SUB vertex; the
instance's own edges disappear; every other edge is kept with its endpoints re-attached, which makes
multi-edges (M > 1) and self-loops (an edge between two nodes of one instance that is not the part's own);
DL(G | S) is the SUBDUE DL of that graph with the global label count L + 1, plus lg |V_S| external-edge bits per
edge endpoint on a SUB vertex (two for a self-loop); DL(S) is S's DL with the global label count L.

Fast (`value`, the default during learning): for the data graph (10^5-10^6 vertices, tens of thousands of
candidates) it works on aggregate statistics: the m instances of a star S with n nodes each lose n - 1 vertices and
n - 1 edges, V' = V - m (n - 1), E' = E - m (n - 1), and the adjacency-row term uses the mean row count K / V for
every row (`dl_aggregate`, exact only when all rows have equal counts). It leaves out the external-edge bits, the
multi-edges and self-loops that re-attachment creates, and uses the local label count of S. These omissions do
NOT cancel in the ratio: they differ between candidates (a candidate with many external edges is favoured), so
the approximation changes the ranking of candidates, not only the scale of the value. Its error against
`exact_value` is measured in `benchmarks/bench_chop_mdl.py` and reported in docs/chop.md.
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


def greedy_disjoint(inst_nodes: np.ndarray) -> np.ndarray:
    """SUBDUE's non-overlapping instance rule: walk the instances in order and keep one when none of its vertices
    is in an instance already kept. `inst_nodes`: (m, n) vertex ids; returns the kept rows' indices."""
    used: set[int] = set()
    keep = []
    for i, row in enumerate(np.asarray(inst_nodes, np.int64)):  # sequential by definition: a greedy rule
        nodes = set(row.tolist())
        if len(nodes) == len(row) and not nodes & used:
            used |= nodes
            keep.append(i)
    return np.asarray(keep, np.int64)


def compress(n_vertices: int, src, dst, inst_nodes: np.ndarray, inst_edges: np.ndarray):
    """SUBDUE's CompressGraph without overlap: (V', src', dst', SUB-endpoint count).

    `inst_nodes` (m, n): the vertices of each instance; `inst_edges` (m, n - 1): indices into (src, dst) of each
    instance's own edges, which disappear. SUB vertices are 0..m-1, the other vertices follow in order."""
    src, dst = np.asarray(src, np.int64), np.asarray(dst, np.int64)
    inst_nodes = np.asarray(inst_nodes, np.int64).reshape(len(inst_nodes), -1)
    m = len(inst_nodes)
    new_id = np.full(n_vertices, -1, np.int64)
    new_id[inst_nodes.ravel()] = np.repeat(np.arange(m), inst_nodes.shape[1])
    rest = np.flatnonzero(new_id < 0)
    new_id[rest] = m + np.arange(len(rest))
    keep = np.ones(len(src), bool)
    keep[np.asarray(inst_edges, np.int64).ravel()] = False
    s2, d2 = new_id[src[keep]], new_id[dst[keep]]
    sub_endpoints = int((s2 < m).sum() + (d2 < m).sum())
    return m + len(rest), s2, d2, sub_endpoints


def _dl_with_labels(v: int, src, dst, n_labels: int) -> float:
    """SUBDUE DL of an explicit directed graph with a given (global) label count."""
    if len(src):
        pair, multi = np.unique(np.asarray(src) * max(v, 1) + np.asarray(dst), return_counts=True)
        k = np.bincount(pair // max(v, 1), minlength=v)
        return dl_from_counts(v, len(src), n_labels, k, int(multi.max()))
    return dl_from_counts(v, 0, n_labels, np.zeros(v), 1)


def exact_value(
    vertex_labels, src, dst, edge_labels, inst_nodes: np.ndarray, inst_edges: np.ndarray, sub_src, sub_dst
) -> tuple[float, float, float, float]:
    """Eq. 3.4 by SUBDUE's compression of an explicit graph: (value, DL(S), DL(G|S), DL(G)).

    Labels are global: L = distinct vertex labels + distinct edge labels of G (one label list, as in SUBDUE,
    with vertex and edge labels in separate namespaces); G | S has one more (SUB). `sub_src`, `sub_dst`: the
    part's own edges over its len(inst_nodes[0]) vertices. Instances must not overlap (`greedy_disjoint`)."""
    vertex_labels = np.asarray(vertex_labels)
    n_labels = len(np.unique(vertex_labels)) + len(np.unique(np.asarray(edge_labels)))
    v = len(vertex_labels)
    dl_g = _dl_with_labels(v, src, dst, n_labels)
    n_s = np.asarray(inst_nodes).shape[1]
    dl_s = _dl_with_labels(n_s, sub_src, sub_dst, n_labels)
    v2, s2, d2, ends = compress(v, src, dst, inst_nodes, inst_edges)
    dl_gs = _dl_with_labels(v2, s2, d2, n_labels + 1) + ends * float(lg(n_s))
    return (dl_s + dl_gs) / max(dl_g, 1e-300), dl_s, dl_gs, dl_g
