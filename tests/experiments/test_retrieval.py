"""Known-answer tests for the spectral descriptor (Eq. 3.6) and the retrieval metrics (Tables 3.1-3.2)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.experiments.retrieval import (
    bullseye,
    distances,
    eigen_descriptors,
    retrieval_table,
    table_views,
    top_k_counts,
)


def test_descriptor_of_a_weighted_pair_and_triangle():
    # graph 0: one symmetric edge of weight 2 -> eigenvalues +-2
    # graph 1: a directed triangle, each way weight 1 -> symmetrised all-ones off-diagonal: eigenvalues 2, -1, -1
    # graph 2: a single one-way edge of weight 4 -> W_sym has 2 off-diagonal -> +-2
    # graph 3: no nodes -> zeros
    n_nodes = np.array([2, 3, 2, 0])
    graph = np.array([0, 0, 1, 1, 1, 1, 1, 1, 2])
    src = np.array([0, 1, 0, 1, 0, 2, 1, 2, 0])
    dst = np.array([1, 0, 1, 0, 2, 0, 2, 1, 1])
    weight = np.array([2, 2, 1, 1, 1, 1, 1, 1, 4.0])
    d = eigen_descriptors(n_nodes, graph, src, dst, weight, k=4)
    assert d.shape == (4, 4)
    np.testing.assert_allclose(np.abs(d[0]), [2, 2, 0, 0], atol=1e-12)
    assert sorted(d[0][:2]) == pytest.approx([-2, 2])
    np.testing.assert_allclose(d[1], [2, -1, -1, 0], atol=1e-12)
    np.testing.assert_allclose(sorted(d[2][:2]), [-2, 2], atol=1e-12)
    np.testing.assert_allclose(d[3], 0)


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_descriptor_invariant_to_node_order_and_matches_dense(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 12))
    w = rng.integers(0, 4, size=(n, n)).astype(float)
    np.fill_diagonal(w, 0)
    s, t = np.nonzero(w)
    d = eigen_descriptors(np.array([n]), np.zeros(len(s), int), s, t, w[s, t], k=5)[0]
    perm = rng.permutation(n)
    inv = np.argsort(perm)
    d2 = eigen_descriptors(np.array([n]), np.zeros(len(s), int), inv[s], inv[t], w[s, t], k=5)[0]
    np.testing.assert_allclose(np.sort(d), np.sort(d2), atol=1e-9)
    dense = np.linalg.eigvalsh(0.5 * (w + w.T))
    expect = dense[np.argsort(-np.abs(dense), kind="stable")][:5]
    np.testing.assert_allclose(np.sort(d[: len(expect)]), np.sort(expect), atol=1e-9)


def test_top_k_and_bullseye_known_answer():
    # nine points on a line, three classes of three, interleaved; nearest others by distance, ties by index
    # (query: its 1st, 2nd, 3rd, 4th neighbours -> own class?):
    #   0 (0, a): 1 b, 2 a, 3 b, 4 a         -> F T F T
    #   1 (1, b): 0 a, 2 a (tie at 1), 3 b, 4 a  -> F F T F
    #   2 (2, a): 1 b, 3 b (tie at 1), 0 a, 4 a  -> F F T T
    #   3 (3, b): 2 a, 1 b, 4 a (tie at 2), 0 a  -> F T F F
    #   4 (5, a): 3 b, 8 b (tie at 2), 2 a, 1 b  -> F F T F
    #   5 (10, c): 6 c, 8 b, 7 c, 4 a        -> T F T F
    #   6 (12, c): 5 c, 7 c (tie at 2), 8 b, 4 a -> T T F F
    #   7 (14, c): 6 c, 5 c, 8 b, 4 a        -> T T F F
    #   8 (7, b): 4 a, 5 c, 3 b, 2 a (tie with 6 at 5) -> F F T F
    x = np.array([[0.0], [1.0], [2.0], [3.0], [5.0], [10.0], [12.0], [14.0], [7.0]])
    labels = np.array(list("ababaccc") + ["b"])
    dist = distances(x)
    np.testing.assert_array_equal(top_k_counts(dist, labels, 4), [3, 4, 5, 2])
    np.testing.assert_array_equal(top_k_counts(dist, labels, 2), [3, 4])
    assert bullseye(dist, labels, 1) == pytest.approx(100 * 3 / 9)
    assert bullseye(dist, labels, 3) == pytest.approx(100 * 12 / 27)
    assert bullseye(dist, labels, 4) == pytest.approx(100 * 14 / 36)
    tab = retrieval_table("toy", "1", dist, labels, top_k=4, bullseye_k=3)
    assert tab.rate.tolist() == pytest.approx([3 / 9, 4 / 9, 5 / 9, 2 / 9])
    t31, t32 = table_views(tab)
    assert list(t31.iloc[0][["Top 1", "Top 2", "Top 3", "Top 4"]]) == ["3/9", "4/9", "5/9", "2/9"]
    assert t32.bullseye.iloc[0] == pytest.approx(100 * 12 / 27)
    # k beyond the others is capped at n - 1
    assert len(top_k_counts(dist[:3, :3], labels[:3], 5)) == 2


def test_distances_are_euclidean():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(7, 3))
    np.testing.assert_allclose(distances(x), np.linalg.norm(x[:, None] - x[None], axis=2), atol=1e-7)


def test_image_descriptors_from_inference_tables():
    import pandas as pd

    from pipeline.experiments.retrieval import image_descriptors

    # image 7: two layer-1 nodes (rids 10, 11) joined both ways, modes 0 and 2 -> weights 1 and 3 -> W_sym = 2
    # image 9: one node, no edges; image 8: absent from the tables
    real = pd.DataFrame({"layer": [1, 1, 1, 2], "rid": [10, 11, 12, 0], "image": [7, 7, 9, 7]})
    edges = pd.DataFrame({"layer": [1, 1], "image": [7, 7], "src": [10, 11], "dst": [11, 10], "edge_label": [0, 2]})
    d = image_descriptors(real, edges, [9, 7, 8], layers=[1, 2], k=2)
    assert d.shape == (3, 4)
    np.testing.assert_allclose(np.sort(d[1, :2]), [-2, 2])
    np.testing.assert_allclose(d[0], 0)
    np.testing.assert_allclose(d[2], 0)
    np.testing.assert_allclose(d[1, 2:], 0)  # one node, no edges at layer 2


def test_query_sample_is_stratified_and_seeded():
    import pandas as pd

    from pipeline.experiments.retrieval import sample_queries

    meta = pd.DataFrame({"id": np.arange(100, 160), "split": ["train", "test"] * 30, "label": np.repeat([0, 1, 2], 20)})
    assert sample_queries(meta, 0, seed=1).id.tolist() == meta.id[meta.split == "test"].tolist()  # 0: all
    assert len(sample_queries(meta, 100, seed=1)) == 30  # more than there are: all
    q = sample_queries(meta, 15, seed=1)
    assert (q.split == "test").all() and q.label.value_counts().tolist() == [5, 5, 5]
    assert q.id.tolist() == sample_queries(meta, 15, seed=1 + 2**32).id.tolist()  # the seed mod 2^32
    assert q.id.tolist() != sample_queries(meta, 15, seed=2).id.tolist()


def test_run_ranks_every_layer_alone_then_together():
    import pandas as pd

    from pipeline.experiments.retrieval import RETRIEVAL_SCHEMA, run

    # four images of two classes; at layer 1 each is a pair of nodes joined with weight 1 (class 0) or 3 (class 1);
    # at layer 2 all look alike (one node, no edges)
    real = pd.DataFrame(
        {
            "layer": [1] * 8 + [2] * 4,
            "rid": list(range(8)) + list(range(4)),
            "image": [0, 0, 1, 1, 2, 2, 3, 3, 0, 1, 2, 3],
        }
    )
    lab = [0, 0, 2, 2]
    edges = pd.DataFrame(
        {"layer": 1, "image": np.repeat([0, 1, 2, 3], 2), "src": [0, 1, 2, 3, 4, 5, 6, 7],
         "dst": [1, 0, 3, 2, 5, 4, 7, 6], "edge_label": np.repeat(lab, 2)}
    )  # fmt: skip
    queries = pd.DataFrame({"id": [0, 2, 1, 3], "label": [0, 1, 0, 1]})  # images 0, 1: class 0; 2, 3: class 1
    logged = []
    t = run("toy", real, edges, queries, [], 2, 2, 1, logged.append)
    assert list(t.columns) == RETRIEVAL_SCHEMA.names and t.layers.tolist() == ["1", "1", "2", "2", "1+2", "1+2"]
    assert t[t.layers == "1"].correct.tolist() == [4, 0]  # layer 1 separates the classes
    assert t[t.layers == "2"].correct.tolist() == [1, 2]  # all tied at layer 2: neighbours by query order
    assert t[t.layers == "1+2"].correct.tolist() == [4, 0] and len(logged) == 3
    assert run("toy", real, edges, queries, [2], 2, 2, 1).layers.tolist()[-2:] == ["2", "2"]


def test_pyramid_retrieval_row_finds_the_same_class():
    """The Section 3.5 descriptor as a retrieval row: two classes of layer-1 configurations (horizontal vs vertical
    strokes of orientation labels 0 and 3), each query's nearest neighbours share its class."""
    import pandas as pd

    from pipeline.experiments.retrieval import pyramid_run

    rng = np.random.default_rng(0)
    rows = []
    for i in range(12):
        c = i % 2
        t = np.arange(8.0)
        x, y = (4 + 2 * t, np.full(8, 10.0 + rng.integers(0, 6))) if c == 0 else (np.full(8, 12.0), 4 + 2 * t)
        rows.append(pd.DataFrame({"layer": 1, "image": 100 + i, "x_img": x, "y_img": y, "part": 3 * c}))
    real = pd.concat(rows, ignore_index=True)
    queries = pd.DataFrame({"id": 100 + np.arange(12), "label": np.arange(12) % 2})
    setting = {"frames": ["raw"], "grid": [1, 2], "upper_weight": 0.5}
    t = pyramid_run("toy", real, queries, {1: 6}, (28, 28), setting, 2, 3)
    assert t.layers.iloc[0] == "pyramid (raw)" and t.correct.tolist() == [12, 12] and t.bullseye.iloc[0] == 100.0
