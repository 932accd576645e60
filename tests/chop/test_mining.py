"""The vectorised star matcher against igraph's VF2, and the beam search (pipeline/chop/mining.py, Section 3.3.3)."""

import igraph as ig
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.chop import mining

N_EDGE = 3


def random_graph(rng, n=40, n_labels=3, p=0.15):
    """A random directed graph with node labels, edge labels and at most one edge per ordered pair."""
    labels = rng.integers(0, n_labels, n)
    adj = rng.random((n, n)) < p
    np.fill_diagonal(adj, False)
    src, dst = np.nonzero(adj)
    e = rng.integers(0, N_EDGE, len(src))
    x, y = rng.integers(0, 20, n), rng.integers(0, 20, n)
    return labels, x, y, src, dst, e


def _vf2(labels, src, dst, e, centre, pairs):
    data = ig.Graph(n=len(labels), edges=list(zip(src.tolist(), dst.tolist())), directed=True)
    k = len(pairs)
    pat = ig.Graph(n=k + 1, edges=[(0, i + 1) for i in range(k)], directed=True)
    colours = dict(color1=labels.tolist(), color2=[centre] + [q // N_EDGE for q in pairs])
    colours.update(edge_color1=e.tolist(), edge_color2=[q % N_EDGE for q in pairs])
    return data, pat, colours


def vf2_count(labels, src, dst, e, centre, pairs):
    data, pat, colours = _vf2(labels, src, dst, e, centre, pairs)
    return data.count_subisomorphisms_vf2(pat, **colours)


def vf2_mappings(labels, src, dst, e, centre, pairs) -> list[tuple]:
    """Every embedding of the star as (centre, node of pair 1, ..., node of pair k), by igraph's VF2."""
    data, pat, colours = _vf2(labels, src, dst, e, centre, pairs)
    return [tuple(m) for m in data.get_subisomorphisms_vf2(pat, **colours)]


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), size=st.integers(1, 3))
def test_matcher_agrees_with_vf2(seed, size):
    rng = np.random.default_rng(seed)
    labels, x, y, src, dst, e = random_graph(rng)
    g = mining.build_index(labels, x, y, src, dst, e, N_EDGE)
    centre = int(rng.integers(0, 3))
    pairs = tuple(sorted(rng.choice(3 * N_EDGE, size, replace=False).tolist()))
    maps = vf2_mappings(labels, src, dst, e, centre, pairs)
    assert mining.count_embeddings(g, centre, pairs) == len(maps) == vf2_count(labels, src, dst, e, centre, pairs)
    # one instance per matching centre: exactly VF2's centres, ascending, and each instance one of its embeddings
    inst = mining.instances(g, centre, pairs)
    assert inst[:, 0].tolist() == sorted({m[0] for m in maps})
    assert {tuple(row) for row in inst.tolist()} <= set(maps)
    # the node chosen for a pair is the nearest carrying it (ties by index), among VF2's choices for that centre
    for row in inst.tolist():
        for j, v in enumerate(row[1:], start=1):
            options = {m[j] for m in maps if m[0] == row[0]}
            assert v == min(options, key=lambda w: ((x[w] - x[row[0]]) ** 2 + (y[w] - y[row[0]]) ** 2, w))


def test_matcher_finds_centres_on_a_known_graph():
    # centre label 0 at nodes 0, 3, 6; node 0 has both pairs (label 1 via edge 0, label 2 via edge 1), node 3
    # only the first, node 6 both with two label-1 candidates (the nearer, node 8, is chosen)
    labels = np.array([0, 1, 2, 0, 1, 2, 0, 1, 1, 2])
    x = np.array([0, 1, 0, 5, 6, 5, 9, 12, 10, 9])
    y = np.zeros(10, int)
    src = np.array([0, 0, 3, 3, 6, 6, 6])
    dst = np.array([1, 2, 4, 5, 7, 8, 9])
    e = np.array([0, 1, 0, 2, 0, 0, 1])
    g = mining.build_index(labels, x, y, src, dst, e, N_EDGE)
    pairs = (1 * N_EDGE + 0, 2 * N_EDGE + 1)
    assert mining.instances(g, 0, pairs).tolist() == [[0, 1, 2], [6, 8, 9]]
    assert sorted({m[0] for m in vf2_mappings(labels, src, dst, e, 0, pairs)}) == [0, 6]
    assert mining.count_embeddings(g, 0, pairs) == 1 + 2


def planted_graph(rng, n_images=40, motif=True):
    """Star motifs (centre 0 with three distinct (node, edge) pairs) in a graph of rare labels."""
    labels, src, dst, e = [], [], [], []
    nid = 0
    for _ in range(n_images):
        if motif:
            ids = np.arange(nid, nid + 4)
            labels += [0, 1, 2, 3]
            src += [ids[0]] * 3
            dst += ids[1:].tolist()
            e += [0, 1, 2]
            nid += 4
        # noise: nodes with labels drawn from a large alphabet, random edges among them
        k = 6
        lab = rng.integers(10, 400, k)
        labels += lab.tolist()
        for a in range(k):
            for b in rng.choice(k, 2, replace=False):
                if a != b:
                    src.append(nid + a)
                    dst.append(nid + b)
                    e.append(int(rng.integers(0, N_EDGE)))
        nid += k
    labels = np.array(labels)
    return labels, np.zeros(len(labels)), np.zeros(len(labels)), np.array(src), np.array(dst), np.array(e)


def test_planted_motif_compresses_noise_does_not():
    rng = np.random.default_rng(1)
    g = mining.build_index(*planted_graph(rng), N_EDGE)
    best = mining.beam_search(g, beam=20, max_size=5, num_best=5)
    assert best and best[0].value < 1
    assert best[0].centre == 0 and best[0].pairs == tuple(sorted([1 * N_EDGE + 0, 2 * N_EDGE + 1, 3 * N_EDGE + 2]))
    assert best[0].support == 40
    g_noise = mining.build_index(*planted_graph(np.random.default_rng(1), motif=False), N_EDGE)
    assert mining.beam_search(g_noise, beam=20, max_size=5, num_best=5) == []
    # Eq. 3.4 of the best noise candidate (ignoring the value < 1 filter) is above 1
    assert all(c.value >= 1 for c in _all_candidates(g_noise))


def _all_candidates(g):
    saved = mining.Candidate
    out = []
    for c, (_nodes, qids, bits) in g.by_label.items():
        for j, q in enumerate(qids):
            m = int(np.bitwise_count(bits[j]).sum())
            if m >= 2:
                from pipeline.chop import mdl

                out.append(
                    saved(
                        c,
                        (int(q),),
                        m,
                        float(mdl.value(m, 2, 3, g.n_nodes, g.n_edges, g.n_labels(), g.max_out_degree())),
                    )
                )
    return out


def test_empty_graph_has_no_candidates():
    g = mining.build_index(
        np.array([0, 1]), np.zeros(2), np.zeros(2), np.array([], int), np.array([], int), np.array([], int), N_EDGE
    )
    assert mining.beam_search(g) == []
    assert len(mining.instances(g, 0, (3,))) == 0
