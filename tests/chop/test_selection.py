"""Algorithm 4's greedy selection to a coverage target (pipeline/chop/selection.py, Section 3.3.4)."""

import numpy as np
import pytest
from scipy import sparse

from pipeline.chop import mining, selection

N_EDGE = 2


def two_motifs(n_common=40, n_rare=3):
    """A frequent star (centre 0 with labels 1, 2, 3) in every image and a rare one (centre 4 with 5) in a few:
    the rare one does not compress the whole graph (value >= 1), yet covering the data needs it."""
    labels, src, dst, e = [], [], [], []
    nid = 0
    for i in range(n_common):
        labels += [0, 1, 2, 3]
        src += [nid] * 3
        dst += [nid + 1, nid + 2, nid + 3]
        e += [0, 1, 0]
        nid += 4
        if i < n_rare:
            labels += [4, 5]
            src.append(nid)
            dst.append(nid + 1)
            e.append(1)
            nid += 2
    labels = np.array(labels)
    zero = np.zeros(len(labels))
    return mining.build_index(labels, zero, zero, np.array(src), np.array(dst), np.array(e), N_EDGE), len(labels)


def _select(stop, num_best, coverage):
    g, n = two_motifs()
    max_value = np.inf if stop == "coverage" else 1.0
    cands = mining.beam_search(g, beam=20, max_size=5, num_best=num_best, max_value=max_value)
    inst = [mining.instances(g, c.centre, c.pairs) for c in cands]
    support = sparse.identity(n, format="csr", dtype=np.float32)  # layer 1: each realisation supports itself
    return selection.select_parts(g, cands, inst, support, coverage, stop), cands


def test_value_stop_falls_short_coverage_stop_reaches_the_target():
    (chosen, values, covered), cands = _select("value", 100, 1.0)
    assert covered < 1.0 and len(chosen) == 1  # the rare star is not in the pool of compressing candidates
    (chosen, values, covered), cands = _select("coverage", 0, 1.0)
    assert covered == 1.0  # every realisation is under a chosen part
    rare = cands[chosen[1]]
    assert rare.centre == 4 and rare.value >= 1.0  # on the whole graph it does not compress ...
    assert values[1] < 1.0  # ... on the graph pruned of the covered part it does
    assert len(chosen) == len(set(chosen)) == 2


def test_coverage_target_below_one_stops_early():
    (chosen, _, covered), _ = _select("coverage", 0, 0.5)
    assert covered >= 0.5 and len(chosen) == 1


def test_frequency_selection_takes_the_most_frequent_first_and_skips_what_adds_nothing():
    g, n = two_motifs()
    cands = mining.beam_search(g, beam=20, max_size=5, num_best=0, max_value=np.inf)
    inst = [mining.instances(g, c.centre, c.pairs) for c in cands]
    support = sparse.identity(n, format="csr", dtype=np.float32)
    chosen, values, covered = selection.select_by_frequency(cands, inst, support, coverage=1.0)
    sup = [cands[j].support for j in chosen]
    assert sup == sorted(sup, reverse=True), "most frequent first"
    assert sup[0] == max(c.support for c in cands)
    assert covered == pytest.approx(1.0), "the rare motif is taken too: frequency, not compression"
    assert len(set(chosen)) == len(chosen)
    # a candidate whose instances add no uncovered realisation is skipped: every chosen one adds coverage
    seen = np.zeros(n, bool)
    for j in chosen:
        cols = np.unique(inst[j].ravel())
        assert not seen[cols].all()
        seen[cols] = True
