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
