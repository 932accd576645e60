"""Shape retrieval with spectral descriptors of CHOP image graphs (thesis Section 3.4.5, Eq. 3.6).

Descriptor of one image at layer l: the weighted adjacency matrix W of its image graph, where an edge a -> b
weighs pi_k, the cluster (mode) index of the edge from MCEC (Eq. 3.2), counted from 1 so that the first mode is not
confused with "no edge" (Eq. 3.6 sets absent edges to 0).

Symmetrisation: the image graph is directed (star edges leave each receptive-field centre, Eq. 3.1) and both
a -> b and b -> a usually exist with different mode indices, because modes are learned per ordered part pair.
We use W_sym = (W + W^T) / 2, so the spectrum is real and does not depend on edge direction; a one-way edge
contributes half its weight to both entries. The descriptor is the `k` eigenvalues of W_sym of largest magnitude
(sign kept), ordered by decreasing magnitude and zero-padded when the graph has fewer than `k` nodes. Zero-padding
is consistent: padding W with empty rows only adds zero eigenvalues.

Layers: one descriptor per layer, concatenated over the layers asked for (all by default; config
`chop_eval.descriptor.layers`). Retrieval ranks by Euclidean distance between descriptors.

Metrics: Top-k counts as in Table 3.1 (for the j-th nearest neighbour, j = 1..k, the number of queries whose j-th
neighbour has the query's class: "37/40"), and the bullseye score as the thesis defines it for Table 3.2 (each
query retrieves its 5 nearest among the others; correct hits over all retrieved, in percent).

Queries: the test split, or a seeded stratified sample of it (`sample_queries`); `run` ranks them by each layer's
descriptors alone and by the chosen layers together.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import pandas as pd
import pyarrow as pa

RETRIEVAL_SCHEMA = pa.schema(
    [
        ("dataset", pa.string()),
        ("layers", pa.string()),
        ("n_queries", pa.int32()),
        ("top_k", pa.int32()),
        ("correct", pa.int32()),
        ("rate", pa.float64()),
        ("bullseye_k", pa.int32()),
        ("bullseye", pa.float64()),
    ]
)


def eigen_descriptors(
    n_nodes: np.ndarray, graph: np.ndarray, src: np.ndarray, dst: np.ndarray, weight: np.ndarray, k: int
) -> np.ndarray:
    """Spectral descriptors of many image graphs at once (Eq. 3.6), one row per graph.

    n_nodes[g]: node count of graph g; edges (graph[e], src[e] -> dst[e]) with local node indices in
    [0, n_nodes[graph[e]]) and weight[e] = mode index + 1. Returns (G, k) float64.
    Graphs are processed in buckets of similar size so a few large graphs do not pad every small one.
    """
    n_nodes = np.asarray(n_nodes, dtype=np.int64)
    graph, src, dst = (np.asarray(a, dtype=np.int64) for a in (graph, src, dst))
    weight = np.asarray(weight, dtype=np.float64)
    n_graphs = len(n_nodes)
    out = np.zeros((n_graphs, k), dtype=np.float64)
    if n_graphs == 0:
        return out
    order = np.argsort(graph, kind="stable")
    graph, src, dst, weight = graph[order], src[order], dst[order], weight[order]
    starts = np.searchsorted(graph, np.arange(n_graphs + 1))
    # buckets by the next power of two of the node count
    bucket = np.ceil(np.log2(np.maximum(n_nodes, 1))).astype(int)
    for b in np.unique(bucket):
        members = np.flatnonzero(bucket == b)
        members = members[n_nodes[members] > 0]
        if len(members) == 0:
            continue
        size = int(n_nodes[members].max())
        mats = np.zeros((len(members), size, size))
        # edges of these graphs, scattered into the stacked matrices
        counts = starts[members + 1] - starts[members]
        idx = (
            np.concatenate([np.arange(starts[g], starts[g + 1]) for g in members]) if counts.sum() else np.zeros(0, int)
        )
        slot = np.repeat(np.arange(len(members)), counts)
        np.add.at(mats, (slot, src[idx], dst[idx]), weight[idx])
        mats = 0.5 * (mats + mats.transpose(0, 2, 1))
        vals = np.linalg.eigvalsh(mats)  # ascending, real (symmetric)
        rank = np.argsort(-np.abs(vals), axis=1, kind="stable")[:, :k]
        top = np.take_along_axis(vals, rank, axis=1)
        out[members, : top.shape[1]] = top
    return out


def distances(desc: np.ndarray) -> np.ndarray:
    """Pairwise Euclidean distances between descriptor rows."""
    desc = np.asarray(desc, dtype=np.float64)
    sq = np.sum(desc**2, axis=1)
    d2 = sq[:, None] + sq[None, :] - 2.0 * desc @ desc.T
    np.fill_diagonal(d2, 0.0)  # exact zero on the diagonal, whatever the rounding
    return np.sqrt(np.maximum(d2, 0.0))


def _neighbours(dist: np.ndarray, k: int) -> np.ndarray:
    """Indices of each query's k nearest others (itself excluded), nearest first; ties by index."""
    d = np.array(dist, dtype=np.float64, copy=True)
    np.fill_diagonal(d, np.inf)
    return np.argsort(d, axis=1, kind="stable")[:, :k]


def top_k_counts(dist: np.ndarray, labels: Sequence, k: int = 4) -> np.ndarray:
    """Table 3.1: for j = 1..k, how many queries have a j-th nearest neighbour of their own class."""
    labels = np.asarray(labels)
    k = min(k, len(labels) - 1)
    nn = _neighbours(dist, k)
    return (labels[nn] == labels[:, None]).sum(axis=0)


def bullseye(dist: np.ndarray, labels: Sequence, k: int = 5) -> float:
    """Table 3.2 as the thesis defines it: correct among each query's k nearest others, over all retrieved (%)."""
    labels = np.asarray(labels)
    k = min(k, len(labels) - 1)
    nn = _neighbours(dist, k)
    return float(100.0 * np.mean(labels[nn] == labels[:, None]))


def retrieval_table(
    dataset: str, layers: str, dist: np.ndarray, labels: Sequence, top_k: int, bullseye_k: int
) -> pd.DataFrame:
    """One row per j = 1..top_k (counts and rate), each carrying the bullseye score."""
    counts = top_k_counts(dist, labels, top_k)
    n = len(labels)
    score = bullseye(dist, labels, bullseye_k)
    return pd.DataFrame(
        {
            "dataset": dataset,
            "layers": layers,
            "n_queries": n,
            "top_k": np.arange(1, len(counts) + 1),
            "correct": counts,
            "rate": counts / n,
            "bullseye_k": bullseye_k,
            "bullseye": score,
        }
    )


def table_views(table: pd.DataFrame) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Table 3.1 layout (one row per dataset, 'Top j' = 'correct/n') and Table 3.2 layout (bullseye %)."""
    keys = ["dataset", "layers"]
    t31 = table.assign(cell=[f"{c}/{n}" for c, n in zip(table.correct, table.n_queries)]).pivot(
        index=keys, columns="top_k", values="cell"
    )
    t31.columns = [f"Top {j}" for j in t31.columns]
    t32 = table.groupby(keys, sort=False).agg(bullseye=("bullseye", "first"), k=("bullseye_k", "first"))
    return t31.reindex(t32.index).reset_index(), t32.reset_index()  # rows in the table's own order


def image_descriptors(
    realisations: pd.DataFrame, edges: pd.DataFrame, image_ids: Sequence[int], layers: Sequence[int], k: int
) -> np.ndarray:
    """Eq. 3.6 descriptors of each image (rows in `image_ids` order), layers concatenated (len(layers) * k).

    `realisations` (layer, rid, image) and `edges` (layer, image, src, dst as rids, edge_label) are what
    `pipeline.chop.inference.infer(..., return_edges=True)` returns; weight = edge_label + 1 (mode index from 1).
    An image with no realisations at a layer gets zeros there.
    """
    image_ids = np.asarray(image_ids, dtype=np.int64)
    row_of = pd.Series(np.arange(len(image_ids)), index=image_ids)
    blocks = []
    for layer in layers:
        r = realisations[realisations.layer == layer]
        e = edges[(edges.layer == layer) & (edges.edge_label >= 0)]
        r = r[r.image.isin(image_ids)]
        e = e[e.image.isin(image_ids)]
        # local node index = rank of the realisation among its image's realisations at this layer
        order = r.sort_values(["image", "rid"])
        local = order.groupby("image").cumcount().to_numpy()
        local_of = pd.Series(local, index=order.rid.to_numpy())
        n_nodes = np.zeros(len(image_ids), dtype=np.int64)
        counts = order.groupby("image").size()
        n_nodes[row_of[counts.index].to_numpy()] = counts.to_numpy()
        desc = eigen_descriptors(
            n_nodes,
            row_of[e.image.to_numpy()].to_numpy(),
            local_of[e.src.to_numpy()].to_numpy(),
            local_of[e.dst.to_numpy()].to_numpy(),
            e.edge_label.to_numpy(dtype=np.float64) + 1.0,
            k,
        )
        blocks.append(desc)
    return np.concatenate(blocks, axis=1) if blocks else np.zeros((len(image_ids), 0))


def sample_queries(meta: pd.DataFrame, max_queries: int | None, seed: int) -> pd.DataFrame:
    """The queries: the test split's rows of a shape dataset, or, when `max_queries` is set and smaller, a seeded
    stratified sample of them (the same fraction of every class, pandas' sample with `seed` mod 2^32)."""
    test = meta[meta.split == "test"]
    if max_queries and max_queries < len(test):
        frac = max_queries / len(test)
        test = test.groupby("label", group_keys=False).sample(frac=frac, random_state=seed % 2**32)
    return test


def run(
    dataset: str,
    realisations: pd.DataFrame,
    edges: pd.DataFrame,
    queries: pd.DataFrame,
    layers: Sequence[int],
    k: int,
    top_k: int,
    bullseye_k: int,
    log: Callable[[str], None] | None = None,
) -> pd.DataFrame:
    """Retrieval among `queries` (rows with id and label) by the descriptors of each layer alone, then of
    `layers` concatenated (empty: every layer); rows of RETRIEVAL_SCHEMA, one block per layer set."""
    found = sorted(realisations.layer.unique())
    chosen = layers or found
    tables = []
    for name, ls in [(str(l), [l]) for l in found] + [("+".join(map(str, chosen)), chosen)]:
        d = image_descriptors(realisations, edges, queries.id.to_numpy(), ls, k)
        tables.append(retrieval_table(dataset, name, distances(d), queries.label.to_numpy(), top_k, bullseye_k))
        if log:
            log(f"layers {name}: top-k {tables[-1].correct.tolist()}, bullseye {tables[-1].bullseye.iloc[0]:.2f}")
    return pd.concat(tables, ignore_index=True)


def pyramid_run(
    dataset: str,
    realisations: pd.DataFrame,
    queries: pd.DataFrame,
    parts_per_layer: dict[int, int],
    image_size: tuple[int, int],
    setting: dict,
    top_k: int,
    bullseye_k: int,
    log: Callable[[str], None] | None = None,
) -> pd.DataFrame:
    """Retrieval by the Section 3.5 pyramid descriptor (`pipeline.experiments.descriptor`) in one fixed setting
    (frames, grid, upper-layer weight: no labels to cross-validate on), Euclidean distance, same queries and metrics
    as `run`; rows named "pyramid (frames)"."""
    from pipeline.experiments import descriptor

    ids = queries.id.to_numpy()
    blocks = descriptor.pyramid_blocks(
        realisations, ids, parts_per_layer, image_size, setting["frames"], setting["grid"]
    )
    w = descriptor.layer_weights(sorted(parts_per_layer), setting["upper_weight"])
    x = blocks.assemble(setting["frames"], setting["grid"], w).toarray()
    name = f"pyramid ({'+'.join(setting['frames'])})"
    table = retrieval_table(dataset, name, distances(x), queries.label.to_numpy(), top_k, bullseye_k)
    if log:
        log(f"{name}: top-k {table.correct.tolist()}, bullseye {table.bullseye.iloc[0]:.2f}")
    return table
