"""Part discovery: SUBDUE-style beam search over star candidates (thesis Section 3.3.3, Algorithm 3).

A candidate is a centre label c and a set Q of distinct (node label, edge label) pairs, kept sorted (the
canonical order of Section 3.3.3, Figure 3.7). Because the pairs are distinct, a centre realisation v is an instance
of (c, Q) iff label(v) = c and Q is contained in the set of (node, edge) pairs of v's out-edges: subgraph matching
reduces to set containment. `GraphIndex` holds, for every centre label, one packed bitset over that label's
realisations per pair id q = node * n_edge_labels + edge; a candidate's instances are the AND of its pairs'
bitsets, counted with popcount, and a child's bitset is its parent's AND one more row, so a whole beam step is a
handful of array operations per parent (no loop over nodes or edges).

Instances: one per matching centre (its support; for Eq. 3.4 the count is capped by `disjoint_bound`, since
SUBDUE compresses with vertex-disjoint instances); the peripheral node chosen for a pair is the nearest neighbour
carrying it (ties by index). `count_embeddings` gives the number of ordered mappings (product of multiplicities),
which is what a general subgraph isomorphism counter (igraph VF2) reports; the tests compare both.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pipeline.chop import mdl


@dataclass
class GraphIndex:
    """Data graph G^l prepared for star matching."""

    labels: np.ndarray  # node label per realisation
    src: np.ndarray  # labelled edges (edge label >= 0), sorted by (src, q, dist, dst)
    dst: np.ndarray
    q: np.ndarray  # pair id node * n_edge + edge
    n_edge: int
    by_label: dict = field(default_factory=dict)  # c -> (nodes (n_c,), qids (n_q,), bits (n_q, nbytes) uint8)
    first_key: np.ndarray | None = None  # sorted src * nq_total + q of each (src, q) group
    first_dst: np.ndarray | None = None  # nearest dst of the group
    mult: np.ndarray | None = None  # size of the group (multiplicity)

    @property
    def n_nodes(self) -> int:
        return len(self.labels)

    @property
    def n_edges(self) -> int:
        return len(self.src)

    @property
    def nq_total(self) -> int:
        return (int(self.labels.max()) + 1 if len(self.labels) else 1) * self.n_edge

    def max_out_degree(self) -> int:
        return int(np.bincount(self.src, minlength=self.n_nodes).max()) if len(self.src) else 0

    def n_labels(self) -> int:
        """L of the data graph: distinct vertex labels + distinct edge labels."""
        return len(np.unique(self.labels)) + (len(np.unique(self.q % self.n_edge)) if len(self.q) else 0)


def build_index(labels, x, y, src, dst, edge_label, n_edge: int) -> GraphIndex:
    """Index a labelled data graph (edges with label -1, i.e. without a mode, are dropped)."""
    labels = np.asarray(labels, np.int64)
    keep = np.asarray(edge_label) >= 0
    src, dst, e = np.asarray(src)[keep], np.asarray(dst)[keep], np.asarray(edge_label, np.int64)[keep]
    q = labels[dst] * n_edge + e
    d2 = (np.asarray(x)[dst] - np.asarray(x)[src]) ** 2 + (np.asarray(y)[dst] - np.asarray(y)[src]) ** 2
    order = np.lexsort((dst, d2, q, src))
    src, dst, q = src[order], dst[order], q[order]
    g = GraphIndex(labels, src, dst, q, n_edge)
    nq = g.nq_total
    key = src * nq + q
    ukey, first, mult = np.unique(key, return_index=True, return_counts=True)
    g.first_key, g.first_dst, g.mult = ukey, dst[first], mult
    usrc, uq = ukey // nq, ukey % nq
    ulab = labels[usrc]
    for c in np.unique(labels):
        nodes = np.flatnonzero(labels == c)
        sel = ulab == c
        qids, qinv = np.unique(uq[sel], return_inverse=True)
        local = np.searchsorted(nodes, usrc[sel])
        dense = np.zeros((len(qids), len(nodes)), bool)
        dense[qinv, local] = True
        g.by_label[int(c)] = (nodes, qids, np.packbits(dense, axis=1))
    return g


def _popcount(bits: np.ndarray) -> np.ndarray:
    return np.bitwise_count(bits).sum(-1, dtype=np.int64)


def _all_bits(n: int) -> np.ndarray:
    return np.packbits(np.ones(n, bool))


def candidate_bits(g: GraphIndex, c: int, pairs) -> np.ndarray:
    """Packed bitset over label-c nodes of the centres matching (c, pairs)."""
    nodes, qids, bits = g.by_label.get(int(c), (np.zeros(0, np.int64), np.zeros(0, np.int64), None))
    out = _all_bits(len(nodes))
    for q in pairs:  # at most maxSize - 1 pairs
        i = np.searchsorted(qids, q)
        if i >= len(qids) or qids[i] != q:
            return np.zeros_like(out)
        out = out & bits[i]
    return out


def match_centres(g: GraphIndex, c: int, pairs) -> np.ndarray:
    """Global indices of the centres that are instances of the star (c, pairs), ascending."""
    nodes = g.by_label.get(int(c), (np.zeros(0, np.int64),))[0]
    if len(nodes) == 0:
        return nodes
    hit = np.unpackbits(candidate_bits(g, c, pairs), count=len(nodes)).astype(bool)
    return nodes[hit]


def _lookup(g: GraphIndex, centres: np.ndarray, q: int):
    key = centres * g.nq_total + q
    pos = np.searchsorted(g.first_key, key)
    return pos


def instances(g: GraphIndex, c: int, pairs) -> np.ndarray:
    """Instances of (c, pairs) as (m, 1 + len(pairs)) node indices: centre, then the nearest neighbour carrying
    each pair in canonical order."""
    centres = match_centres(g, c, pairs)
    cols = [centres]
    for q in pairs:
        cols.append(g.first_dst[_lookup(g, centres, q)])
    return np.column_stack(cols).astype(np.int64) if len(cols) > 1 else centres[:, None]


def count_embeddings(g: GraphIndex, c: int, pairs) -> int:
    """Ordered mappings of the star into the data graph (sum over centres of product of multiplicities)."""
    centres = match_centres(g, c, pairs)
    prod = np.ones(len(centres), np.float64)
    for q in pairs:
        prod *= g.mult[_lookup(g, centres, q)]
    return int(prod.sum())


@dataclass
class Candidate:
    centre: int
    pairs: tuple  # sorted pair ids q
    support: int  # matching centres
    value: float  # Eq. 3.4

    @property
    def n_nodes(self) -> int:
        return 1 + len(self.pairs)


def n_labels_star(c: int, pairs: tuple, n_edge: int) -> int:
    return len({c, *[q // n_edge for q in pairs]}) + len({q % n_edge for q in pairs})


def disjoint_bound(c: int, pairs: tuple, n_edge: int, label_counts) -> int:
    """An upper bound on the number of vertex-disjoint instances (SUBDUE compresses with non-overlapping
    instances): for every label in the star, the realisations carrying it divided by its multiplicity.
    `label_counts`: realisations per label (a list: this runs for every evaluated child)."""
    mult: dict[int, int] = {}
    for lab in (c, *[q // n_edge for q in pairs]):
        mult[lab] = mult.get(lab, 0) + 1
    return min(label_counts[lab] // k for lab, k in mult.items())


def beam_search(
    g: GraphIndex,
    beam: int = 100,
    max_size: int = 10,
    num_best: int = 100,
    min_support: int = 2,
    max_value: float = 1.0,
) -> list[Candidate]:
    """Algorithm 3: grow star candidates one (edge, node) pair at a time from single nodes, evaluate each child
    with Eq. 3.4, keep the `beam` best children as next parents, stop at `max_size` nodes or an empty beam;
    return the `num_best` best candidates found (only those with value < `max_value`: 1 = those that compress;
    num_best 0 = all of them, the whole candidate list G^l that Algorithm 4 selects from), best first."""
    if g.n_edges == 0:
        return []
    v, e, ldata, b = g.n_nodes, g.n_edges, g.n_labels(), g.max_out_degree()
    label_counts = np.bincount(g.labels).tolist()
    parents = [(c, (), _all_bits(len(nodes))) for c, (nodes, _, _) in g.by_label.items()]
    part_list: dict[tuple, Candidate] = {}
    for _ in range(max_size - 1):
        keys, counts, origin = [], [], []
        seen = set()
        for pi, (c, pairs, bits) in enumerate(parents):  # loop over beam parents (<= beam), not nodes
            _, qids, qbits = g.by_label[c]
            cnt = _popcount(qbits & bits)
            for j in np.flatnonzero(cnt >= min_support):
                q = int(qids[j])
                if q in pairs:
                    continue
                key = (c, tuple(sorted(pairs + (q,))))
                if key in seen or key in part_list:
                    continue
                seen.add(key)
                keys.append(key)
                counts.append(int(cnt[j]))
                origin.append((pi, j))
        if not keys:
            break
        n_nodes = np.array([1 + len(k[1]) for k in keys])
        n_ls = np.array([n_labels_star(k[0], k[1], g.n_edge) for k in keys])
        m_eff = np.minimum(counts, [disjoint_bound(k[0], k[1], g.n_edge, label_counts) for k in keys])
        vals = mdl.value(m_eff, n_nodes, n_ls, v, e, ldata, b)
        for k, cnt_k, val in zip(keys, counts, vals):
            part_list[k] = Candidate(k[0], k[1], cnt_k, float(val))
        top = np.argsort(vals, kind="stable")[:beam]
        nxt = []
        for t in top:  # the beam's children get their bitsets: parent AND one pair row
            pi, j = origin[t]
            c, _, bits = parents[pi]
            nxt.append((c, keys[t][1], bits & g.by_label[c][2][j]))
        parents = nxt
    best = sorted(part_list.values(), key=lambda cd: (cd.value, -cd.support, cd.centre, cd.pairs))
    best = [cd for cd in best if cd.value < max_value]
    return best[:num_best] if num_best > 0 else best
