"""Greedy MDL part selection over layer-1 supports (thesis Section 3.3.4, Algorithm 4, Eq. 3.5).

Eq. 3.5 asks for the graphs G^l = argmin_j value(G^l_j, G^l) that minimise the description length of the data
graph (value: Eq. 3.4, `pipeline.chop.mdl.value`); Algorithm 4 approximates it greedily, one argmin per step.
The support of a realisation is the set of layer-1 realisations under it (a sparse boolean row). Starting from the
whole data graph, the candidate with the best Eq. 3.4 value on the current (pruned) graph (the argmin of Eq. 3.5)
joins P^{l+1}; its support counts as covered; realisations whose support is fully covered are pruned from the graph (they no longer
count in V and E, and an instance counts only while it still touches uncovered support); repeat until the covered
fraction of layer-1 realisations reaches `coverage`, or (`stop="value"`) no remaining candidate compresses
(value >= 1). Algorithm 4's own stop is step 5, "until all training data is covered": with `stop="coverage"`
the argmin continues past value 1 among the candidates that still touch uncovered support, until the coverage
target or until no candidate adds coverage.
"""

from __future__ import annotations

import numpy as np
from scipy import sparse

from pipeline.chop import mdl
from pipeline.chop.mining import GraphIndex, disjoint_bound, n_labels_star


def instance_supports(inst_nodes: list[np.ndarray], support: sparse.csr_matrix) -> sparse.csr_matrix:
    """Supports of all instances of all candidates, stacked: (total instances, layer-1 realisations)."""
    rows = np.concatenate(
        [
            np.repeat(np.arange(len(a)), a.shape[1]) + off
            for a, off in zip(inst_nodes, np.cumsum([0] + [len(a) for a in inst_nodes])[:-1])
        ]
    )
    cols = np.concatenate([a.ravel() for a in inst_nodes])
    n = sum(len(a) for a in inst_nodes)
    a = sparse.csr_matrix((np.ones(len(cols), np.float32), (rows, cols)), shape=(n, support.shape[0]))
    s = (a @ support).tocsr()
    s.data[:] = 1.0
    return s


def select_parts(
    g: GraphIndex,
    candidates,
    inst_nodes: list[np.ndarray],
    support: sparse.csr_matrix,
    coverage: float = 0.95,
    stop: str = "value",
):
    """Algorithm 4: the greedy argmin of Eq. 3.5, repeated on the pruned graph. Returns (chosen candidate indices
    in selection order, their Eq. 3.4 values at selection, covered fraction of layer-1 realisations).
    `stop`: "value" also stops when the best value reaches 1; "coverage" only at the coverage target (step 5)."""
    if stop not in ("value", "coverage"):
        raise ValueError(f"stop must be 'value' or 'coverage', not {stop!r}")
    if not candidates:
        return [], [], 0.0
    isup = instance_supports(inst_nodes, support)
    owner = np.repeat(np.arange(len(candidates)), [len(a) for a in inst_nodes])
    n_nodes = np.array([c.n_nodes for c in candidates])
    n_ls = np.array([n_labels_star(c.centre, c.pairs, g.n_edge) for c in candidates])
    ldata, b = g.n_labels(), g.max_out_degree()
    covered = np.zeros(support.shape[1], bool)
    chosen, values = [], []
    n1 = support.shape[1]
    while True:
        unc = (~covered).astype(np.float32)
        alive = (support @ unc) > 0
        v_u = int(alive.sum())
        e_u = int((alive[g.src] & alive[g.dst]).sum())
        m_u = np.bincount(owner, weights=(isup @ unc) > 0, minlength=len(candidates))
        counts_u = np.bincount(g.labels[alive], minlength=len(np.bincount(g.labels))).tolist()
        m_u = np.minimum(m_u, [disjoint_bound(c.centre, c.pairs, g.n_edge, counts_u) for c in candidates])
        vals = mdl.value(m_u, n_nodes, n_ls, v_u, e_u, ldata, b)
        vals[chosen] = np.inf
        vals[m_u == 0] = np.inf
        j = int(np.argmin(vals))  # Eq. 3.5 on the current graph: the candidate of least value(G_j, G) (Eq. 3.4)
        if not np.isfinite(vals[j]) or (stop == "value" and vals[j] >= 1.0):
            break
        chosen.append(j)
        values.append(float(vals[j]))
        covered[isup[owner == j].indices] = True
        if covered.sum() >= coverage * n1:
            break
    return chosen, values, float(covered.mean())


def select_by_frequency(candidates, inst_nodes: list[np.ndarray], support: sparse.csr_matrix, coverage: float = 0.95):
    """The no-MDL ablation of Algorithm 4: candidates taken most frequent first (matching centres, ties by the
    beam's order), each kept when it covers some still uncovered layer-1 realisation, until the coverage target.
    Returns what `select_parts` returns; the values are the candidates' Eq. 3.4 values on the whole graph."""
    if not candidates:
        return [], [], 0.0
    isup = instance_supports(inst_nodes, support)
    owner = np.repeat(np.arange(len(candidates)), [len(a) for a in inst_nodes])
    covered = np.zeros(support.shape[1], bool)
    chosen, values = [], []
    order = np.argsort([-c.support for c in candidates], kind="stable")
    for j in order:  # sequential by definition: each step depends on what the last one covered
        cols = isup[owner == j].indices
        if cols.size == 0 or covered[cols].all():
            continue
        chosen.append(int(j))
        values.append(float(candidates[j].value))
        covered[cols] = True
        if covered.sum() >= coverage * support.shape[1]:
            break
    return chosen, values, float(covered.mean())
