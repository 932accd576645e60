"""Known-answer tests for SUBDUE's description length and Eq. 3.4 (pipeline/chop/mdl.py, Section 3.3.3)."""

import numpy as np
import pytest

from pipeline.chop import mdl


def test_single_vertex_is_free():
    # V = 1, E = 0, L = 1: lg 1 + 1 lg 1 = 0; rows 2 lg 1 + lg C(1, 0) = 0; edges (0 + 1) lg 1 = 0
    assert mdl.graph_dl(["A"], [], [], []) == pytest.approx(0.0)


def test_one_edge_by_hand():
    # V = 2, E = 1, L = 3 (A, B, x). vertex 1 + 2 lg 3; rows 3 lg 2 + lg C(2,1) + lg C(2,0) = 4;
    # edges 1 (1 + lg 3) + 2 lg 1
    expected = (1 + 2 * np.log2(3)) + 4 + (1 + np.log2(3))
    assert mdl.graph_dl(["A", "B"], [0], [1], ["x"]) == pytest.approx(expected)
    assert expected == pytest.approx(10.754888, abs=1e-6)


def test_star_by_hand_and_star_dl():
    # centre A -> B (x), B (y), C (x): V = 4, E = 3, L = 3 + 2 = 5.
    # vertex lg 4 + 4 lg 5; rows 5 lg 4 + lg C(4, 3) = 10 + 2; edges 3 (1 + lg 5) + 4 lg 1
    expected = (2 + 4 * np.log2(5)) + 12 + 3 * (1 + np.log2(5))
    assert expected == pytest.approx(33.253496, abs=1e-6)
    assert mdl.graph_dl(["A", "B", "B", "C"], [0, 0, 0], [1, 2, 3], ["x", "y", "x"]) == pytest.approx(expected)
    assert float(mdl.star_dl(4, 5)) == pytest.approx(expected)


def test_multi_edges_count_m():
    # two parallel edges A -> A (x, x): V = 2, E = 2, L = 2, M = 2, K = 1.
    # vertex 1 + 2; rows 3 lg 2 + lg C(2, 1) = 4; edges 2 (1 + 1) + (1 + 1) lg 2 = 6
    assert mdl.graph_dl(["A", "A"], [0, 0], [1, 1], ["x", "x"]) == pytest.approx(13.0)


def test_aggregate_equals_exact_for_regular_rows():
    # a directed 4-cycle: every row has one 1 -> mean-row approximation is exact
    exact = mdl.graph_dl(["A"] * 4, [0, 1, 2, 3], [1, 2, 3, 0], ["x"] * 4)
    assert float(mdl.dl_aggregate(4, 4, 2, 1)) == pytest.approx(exact)


def test_value_no_instances_does_not_compress_and_many_do():
    v, e, L, b = 10_000, 60_000, 16, 12
    assert mdl.value(0, 3, 4, v, e, L, b) > 1.0
    vals = mdl.value(np.array([10, 100, 1000]), 3, 4, v, e, L, b)
    assert vals[2] < 1.0
    assert np.all(np.diff(vals) < 0)  # more instances, better compression


def test_exact_compression_by_hand():
    # G: a1 -e-> b1, a2 -e-> b2, b1 -f-> a2 (vertices 0..3 = a1, b1, a2, b2); S = A -e-> B; L = 2 + 2 = 4.
    # DL(G): vertex lg 4 + 4 lg 4 = 10; rows 5 lg 2 + 3 lg C(4, 1) = 11; edges 3 (1 + lg 4) = 9 -> 30
    # DL(S): vertex lg 2 + 2 lg 4 = 5; rows 3 lg 2 + lg C(2, 1) = 4; edges 1 + lg 4 = 3 -> 12 (global L = 4)
    # G|S: SUB1 -f-> SUB2, L = 5: vertex 1 + 2 lg 5; rows 3 lg 2 + lg C(2, 1) = 4; edges 1 + lg 5;
    #      external-edge bits: 2 SUB endpoints x lg |V_S| = 2
    labels, src, dst, elab = ["A", "B", "A", "B"], [0, 2, 1], [1, 3, 2], ["e", "e", "f"]
    inst, inst_edges = np.array([[0, 1], [2, 3]]), np.array([[0], [1]])
    value, dl_s, dl_gs, dl_g = mdl.exact_value(labels, src, dst, elab, inst, inst_edges, [0], [1])
    assert dl_g == pytest.approx(30.0) and dl_s == pytest.approx(12.0)
    assert dl_gs == pytest.approx((1 + 2 * np.log2(5)) + 4 + (1 + np.log2(5)) + 2)
    assert value == pytest.approx((12 + dl_gs) / 30) and value == pytest.approx(0.898859, abs=1e-6)


def test_exact_compression_makes_self_loops_and_multi_edges():
    # as above plus b1 -f-> a1 (inside instance 1, not S's edge: a self-loop on SUB1) and b1 -f-> b2 (a second
    # SUB1 -> SUB2 edge: M = 2). DL(G): V 4, E 5, rows k = 1, 3, 1, 0, B = 3:
    # vertex 10; rows 5 lg 4 + 2 lg C(4, 1) + lg C(4, 3) = 16; edges 5 (1 + 2) = 15 -> 41
    # G|S: V 2, E 3, L 5; rows k = 2, 0, B = 2: 3 lg 3 + lg C(2, 2) = 3 lg 3; edges 3 (1 + lg 5) + (2 + 1) lg 2;
    #      external bits: self-loop 2 + two SUB1 -> SUB2 edges 2 x 2 = 6 endpoints x lg 2
    labels = ["A", "B", "A", "B"]
    src, dst, elab = [0, 1, 2, 1, 1], [1, 0, 3, 2, 3], ["e", "f", "e", "f", "f"]
    inst, inst_edges = np.array([[0, 1], [2, 3]]), np.array([[0], [2]])
    value, dl_s, dl_gs, dl_g = mdl.exact_value(labels, src, dst, elab, inst, inst_edges, [0], [1])
    assert dl_g == pytest.approx(41.0)
    expected = (1 + 2 * np.log2(5)) + 3 * np.log2(3) + (3 * (1 + np.log2(5)) + 3) + 6
    assert dl_gs == pytest.approx(expected) and value == pytest.approx(1.008891, abs=1e-6)
    v2, s2, d2, ends = mdl.compress(4, src, dst, inst, inst_edges)
    assert v2 == 2 and sorted(zip(s2.tolist(), d2.tolist())) == [(0, 0), (0, 1), (0, 1)] and ends == 6


def test_greedy_disjoint_keeps_first_come_non_overlapping_instances():
    assert mdl.greedy_disjoint(np.array([[0, 1], [1, 2], [3, 4], [4, 0], [5, 6]])).tolist() == [0, 2, 4]
    assert mdl.greedy_disjoint(np.array([[2, 2], [3, 4]])).tolist() == [1]  # a repeated vertex is no instance
