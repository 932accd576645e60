"""CHOP vocabulary learning, layer by layer (thesis Algorithm 1, Sections 3.2.1 and 3.3.2-3.3.6).

`learn_layer` is one step Psi_{l,l+1} (Eq. 3.3): image graphs of R^l (Section 3.1, Eq. 3.1), modes M^l by MCEC
(3.3.2, Eq. 3.2), candidates by beam search (3.3.3, Algorithm 3), MDL selection (3.3.4, Algorithm 4), optional OR
grouping (3.3.5), and the next layer's realisations (3.3.6: position = mean of the nodes, downsampling, max pooling
per (image, label, pooled cell) with a seeded choice). `next_layer` is shared with inference (Algorithm 2), so
inference on the training images reproduces learning's realisations.
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass, field

import numpy as np
import pandas as pd
import pyarrow as pa
from scipy import sparse

from pipeline.chop import grouping, mcec, mining, selection
from pipeline.chop.graphs import build_edges


@dataclass
class Params:
    """Learning parameters; defaults are Section 3.4's (theta 6, c0 10, rad 7, downsampling 0.5, beam 100,
    maxSize 10, no OR grouping)."""

    theta: int = 6
    filter_size: int = 7
    filter_sigma: float = 1.0
    nms_radius: float = 1.0
    threshold: float = 0.15
    rad: int = 7
    downsampling: float = 0.5
    c0: int = 10
    alpha: float = 1.0
    bandwidth: float = 1.5  # MCEC Parzen sigma in offset cells (not fixed by the thesis)
    beam: int = 100
    max_size: int = 10
    num_best: int = 100
    min_support: int = 2
    coverage: float = 0.95
    selection_stop: str = "value"
    selection: str = "mdl"  # "frequency": the no-MDL ablation (selection.select_by_frequency)
    or_grouping: bool = False
    or_threshold: float = 0.15
    max_layers: int = 10
    seed: int = 0

    @classmethod
    def from_dict(cls, d: dict) -> Params:
        names = set(cls.__dataclass_fields__)
        return cls(**{k: v for k, v in d.items() if k in names})

    def to_json(self) -> str:
        return json.dumps(asdict(self), sort_keys=True)


@dataclass
class Realisations:
    """R^l: one entry per realisation (arrays), children padded with -1, supports as sparse rows over R^1."""

    image: np.ndarray
    x: np.ndarray
    y: np.ndarray
    x_img: np.ndarray
    y_img: np.ndarray
    part: np.ndarray
    label: np.ndarray
    children: np.ndarray  # (n, k) int64, -1 padded
    support: sparse.csr_matrix  # (n, |R^1|)

    def __len__(self) -> int:
        return len(self.image)

    def take(self, idx: np.ndarray) -> Realisations:
        return Realisations(
            self.image[idx],
            self.x[idx],
            self.y[idx],
            self.x_img[idx],
            self.y_img[idx],
            self.part[idx],
            self.label[idx],
            self.children[idx],
            self.support[idx],
        )


def layer1_realisations(layer1: pd.DataFrame) -> Realisations:
    """R^1 from feature rows (image, x, y, part), canonical order (image, y, x)."""
    df = layer1.sort_values(["image", "y", "x"], kind="stable")
    n = len(df)
    x = df["x"].to_numpy(np.int64)
    y = df["y"].to_numpy(np.int64)
    part = df["part"].to_numpy(np.int64)
    return Realisations(
        df["image"].to_numpy(np.int64),
        x,
        y,
        x.astype(np.float64),
        y.astype(np.float64),
        part,
        part.copy(),
        np.zeros((n, 0), np.int64),
        sparse.identity(n, np.float32, format="csr"),
    )


def _splitmix(z: np.ndarray) -> np.ndarray:
    z = z.astype(np.uint64)
    with np.errstate(over="ignore"):
        z = z + np.uint64(0x9E3779B97F4A7C15)
        z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
        return z ^ (z >> np.uint64(31))


def pool_priority(seed: int, layer: int, image, label, cx, cy, clabel) -> np.ndarray:
    """The seeded random draw of max pooling: a hash of the realisation's identity (image, label, its centre
    child's position and label), so the choice does not depend on the order or the set of images."""
    h = _splitmix(np.full(len(image), int(seed) % (1 << 64), np.uint64))
    for v in (np.full(len(image), layer), image, label, cx, cy, clabel):
        h = _splitmix(h ^ np.asarray(v, np.int64).astype(np.uint64))
    return h


def max_pool(image, label, x, y, priority) -> np.ndarray:
    """Max pooling (Section 3.3.6): keep one realisation per (image, label, cell), the one with the highest
    priority (all activations are equal, so the priority is the seeded draw). Returns kept indices sorted by
    (image, label, y, x). Idempotent: pooling a pooled set keeps it all."""
    if len(image) == 0:
        return np.zeros(0, np.int64)
    order = np.lexsort((~np.asarray(priority, np.uint64), x, y, label, image))
    key = np.column_stack([image, label, y, x])[order]
    first = np.ones(len(order), bool)
    first[1:] = (key[1:] != key[:-1]).any(1)
    return order[first]


def image_graph(r: Realisations, rad: int, chunk: int = 500_000):
    """Image graphs of R^l (Eq. 3.1). Above layer 1, two realisations whose layer-1 supports overlap are not
    connected: a composition's children must describe different data (otherwise a part could be built from
    realisations of the same few layer-1 features, e.g. neighbouring copies along one line), which SUBDUE's
    compression with vertex-disjoint instances implies at layer 1."""
    src, dst = build_edges(r.image, r.x, r.y, rad)
    if len(src) == 0 or r.support.shape[0] == 0 or r.support.nnz == r.support.shape[0] == r.support.shape[1]:
        return src, dst  # layer 1: every support is a single distinct feature
    keep = np.empty(len(src), bool)
    sup = r.support.tocsr()
    for a in range(0, len(src), chunk):  # chunks of edges bound the memory of the row products
        ov = sup[src[a : a + chunk]].multiply(sup[dst[a : a + chunk]]).sum(1)
        keep[a : a + chunk] = np.asarray(ov).ravel() == 0
    return src[keep], dst[keep]


def label_graph(r: Realisations, modes: pd.DataFrame | mcec.ModeTable, rad: int):
    """Image graphs of R^l (Eq. 3.1) with edge labels from the modes (Section 3.3.2; a modes table of one layer
    or its prebuilt ModeTable)."""
    src, dst = image_graph(r, rad)
    table = modes if isinstance(modes, mcec.ModeTable) else mcec.ModeTable.from_modes(modes, rad)
    e = table.label(r.label[src], r.label[dst], r.x[dst] - r.x[src], r.y[dst] - r.y[src])
    return src, dst, e


def next_layer(
    r: Realisations,
    g: mining.GraphIndex,
    parts: list[tuple[int, tuple]],
    labels: np.ndarray,
    params: Params,
    layer: int,
) -> Realisations:
    """R^{l+1} from the instances of the parts (Section 3.3.6): position = mean of the nodes, downsampled by
    params.downsampling to integer cells, then max pooling per (image, label, cell)."""
    cols = {k: [] for k in ("image", "x", "y", "xi", "yi", "part", "ch", "cx", "cy", "cl")}
    width = params.max_size
    present = {c: set(q.tolist()) for c, (_, q, _) in g.by_label.items()} if g is not None else {}
    for i, (c, pairs) in enumerate(parts):  # loop over parts
        if not present.get(c, set()).issuperset(pairs):
            continue  # a pair the graph lacks: no instance (cheap test first, it matters for one-image inference)
        inst = mining.instances(g, c, pairs)
        if len(inst) == 0:
            continue
        cols["image"].append(r.image[inst[:, 0]])
        cols["x"].append(np.floor(params.downsampling * r.x[inst].mean(1)).astype(np.int64))
        cols["y"].append(np.floor(params.downsampling * r.y[inst].mean(1)).astype(np.int64))
        cols["xi"].append(r.x_img[inst].mean(1))
        cols["yi"].append(r.y_img[inst].mean(1))
        cols["part"].append(np.full(len(inst), i, np.int64))
        ch = np.full((len(inst), width), -1, np.int64)
        ch[:, : inst.shape[1]] = inst
        cols["ch"].append(ch)
        cols["cx"].append(r.x[inst[:, 0]])
        cols["cy"].append(r.y[inst[:, 0]])
        cols["cl"].append(r.label[inst[:, 0]])
    n1 = r.support.shape[1]
    if not cols["image"]:
        return Realisations(
            *(np.zeros(0, np.int64) for _ in range(7)),
            np.zeros((0, width), np.int64),
            sparse.csr_matrix((0, n1), dtype=np.float32),
        )
    a = {k: np.concatenate(v) for k, v in cols.items()}
    lab = np.asarray(labels, np.int64)[a["part"]]
    pri = pool_priority(params.seed, layer + 1, a["image"], lab, a["cx"], a["cy"], a["cl"])
    keep = max_pool(a["image"], lab, a["x"], a["y"], pri)
    ch = a["ch"][keep]
    rows = np.repeat(np.arange(len(keep)), (ch >= 0).sum(1))
    ind = sparse.csr_matrix((np.ones(len(rows), np.float32), (rows, ch[ch >= 0])), shape=(len(keep), len(r)))
    sup = (ind @ r.support).tocsr()
    sup.data[:] = 1.0
    return Realisations(
        a["image"][keep], a["x"][keep], a["y"][keep], a["xi"][keep], a["yi"][keep], a["part"][keep], lab[keep], ch, sup
    )


@dataclass
class LayerResult:
    modes: pd.DataFrame
    parts: pd.DataFrame  # new parts P^{l+1} (may be empty)
    next: Realisations | None
    projections: list  # mean-shape projections of the new parts' labels (by label)
    status: dict = field(default_factory=dict)


def part_rows(layer: int, parts: list[tuple[int, tuple]], labels, n_edge: int, freq, n_real, values, sel_values):
    return pd.DataFrame(
        {
            "layer": np.full(len(parts), layer, np.int32),
            "part": np.arange(len(parts), dtype=np.int32),
            "label": np.asarray(labels, np.int32),
            "centre": np.array([c for c, _ in parts], np.int32),
            "node_labels": [[int(q) // n_edge for q in p] for _, p in parts],
            "edge_labels": [[int(q) % n_edge for q in p] for _, p in parts],
            "n_nodes": np.array([1 + len(p) for _, p in parts], np.int32),
            "frequency": np.asarray(freq, np.int64),
            "n_realisations": np.asarray(n_real, np.int64),
            "value": np.asarray(values, np.float64),
            "selection_value": np.asarray(sel_values, np.float64),
            "descriptor": [[] for _ in parts],
        }
    )


def learn_layer(
    r: Realisations, layer: int, params: Params, prev_proj: dict[int, np.ndarray], rng: np.random.Generator, log=None
) -> LayerResult:
    """One step Psi_{l,l+1} (Eq. 3.3) of Algorithm 1 on R^l; stops (next = None) when no edges remain or no candidate
    compresses (value >= 1)."""
    say = log.info if log else (lambda *a: None)
    t0 = time.perf_counter()
    status = {"layer": layer, "n_realisations": len(r), "n_layer1": int(r.support.shape[1]), "continue": False}
    src, dst = image_graph(r, params.rad)
    status["n_edges"] = int(len(src))
    if len(src) == 0:
        status["reason"] = f"no edges in the layer-{layer} image graphs: learning stops at layer {layer}"
        (log.warning if log and layer == 1 else say)(status["reason"])  # a dataset without any edges
        return LayerResult(
            mcec.fit_modes(np.zeros((0, 2), np.int64), np.zeros((0, 1)), np.zeros((0, 1), int), params.rad, layer),
            part_rows(layer + 1, [], [], params.c0, [], [], [], []),
            None,
            {},
            status,
        )
    modes = mcec.learn_modes(
        r.label[src],
        r.label[dst],
        r.x[dst] - r.x[src],
        r.y[dst] - r.y[src],
        params.rad,
        layer,
        c0=params.c0,
        alpha=params.alpha,
        bandwidth=params.bandwidth,
        rng=rng,
    )
    t1 = time.perf_counter()
    table = mcec.ModeTable.from_modes(modes, params.rad)
    e = table.label(r.label[src], r.label[dst], r.x[dst] - r.x[src], r.y[dst] - r.y[src])
    g = mining.build_index(r.label, r.x, r.y, src, dst, e, params.c0)
    # coverage-first selection (Algorithm 4 step 5) may need parts that do not compress on their own
    max_value = np.inf if params.selection_stop == "coverage" else 1.0
    cands = mining.beam_search(g, params.beam, params.max_size, params.num_best, params.min_support, max_value)
    t2 = time.perf_counter()
    status.update(n_modes=int(len(modes)), n_candidates=len(cands))
    if not cands:
        status["reason"] = f"no candidate compresses the layer-{layer} graph (value >= 1): learning stops"
        say(status["reason"])
        return LayerResult(modes, part_rows(layer + 1, [], [], params.c0, [], [], [], []), None, {}, status)
    inst = [mining.instances(g, c.centre, c.pairs) for c in cands]
    if params.selection == "frequency":
        chosen, sel_vals, covered = selection.select_by_frequency(cands, inst, r.support, params.coverage)
    else:
        chosen, sel_vals, covered = selection.select_parts(
            g, cands, inst, r.support, params.coverage, params.selection_stop
        )
    t3 = time.perf_counter()
    parts = [(cands[j].centre, cands[j].pairs) for j in chosen]
    scale = (1.0 / params.downsampling) ** (layer - 1)
    proj = grouping.project_parts(parts, prev_proj, modes, params.c0, scale)
    desc = np.array([grouping.shape_context(p) for p in proj]) if proj else np.zeros((0, 40))
    labels = grouping.group(desc, params.or_threshold) if params.or_grouping else np.arange(len(parts))
    nxt = next_layer(r, g, parts, labels, params, layer)
    t4 = time.perf_counter()
    n_real = np.bincount(nxt.part, minlength=len(parts))
    pdf = part_rows(
        layer + 1,
        parts,
        labels,
        params.c0,
        [cands[j].support for j in chosen],
        n_real,
        [cands[j].value for j in chosen],
        sel_vals,
    )
    pdf["descriptor"] = [d.astype(np.float32).tolist() for d in desc]
    label_proj = {}
    for lab, p in zip(labels, proj):
        label_proj.setdefault(int(lab), p)  # a group is drawn by its best part
    status.update(
        {
            "continue": len(nxt) > 0,
            "n_parts": len(parts),
            "coverage": covered,
            "n_next": int(len(nxt)),
            "reason": "ok" if len(nxt) else "no realisations",
            "seconds": {"modes": t1 - t0, "mining": t2 - t1, "selection": t3 - t2, "next_layer": t4 - t3},
        }
    )
    say(
        "layer %d -> %d: %d realisations, %d edges, %d modes, %d candidates, %d parts (coverage %.3f), "
        "%d next realisations; %.2fs",
        layer,
        layer + 1,
        len(r),
        len(src),
        len(modes),
        len(cands),
        len(parts),
        covered,
        len(nxt),
        t4 - t0,
    )
    return LayerResult(modes, pdf, nxt, label_proj, status)


def learn(layer1: pd.DataFrame, params: Params, log=None):
    """Algorithm 1 end to end in memory (benchmarks, tests). Returns (list of R^l, parts DataFrame, modes
    DataFrame, list of per-layer status dicts)."""
    params = params if isinstance(params, Params) else Params.from_dict(dict(params))
    r = layer1_realisations(layer1)
    layers = [r]
    counts = np.bincount(r.part, minlength=params.theta)
    parts = [
        part_rows(
            1,
            [(-1, ())] * params.theta,
            np.arange(params.theta),
            params.c0,
            counts,
            counts,
            np.full(params.theta, np.nan),
            np.full(params.theta, np.nan),
        )
    ]
    parts[0]["centre"] = -1
    parts[0]["n_nodes"] = 1
    parts[0]["node_labels"] = [[] for _ in range(params.theta)]
    parts[0]["edge_labels"] = [[] for _ in range(params.theta)]
    modes, statuses = [], []
    proj = grouping.layer1_projections(params.theta)
    for layer in range(1, params.max_layers):
        rng = np.random.default_rng([params.seed, layer])
        res = learn_layer(r, layer, params, proj, rng, log)
        statuses.append(res.status)
        if len(res.modes):
            modes.append(res.modes)
        if res.next is None or len(res.next) == 0:
            break
        parts.append(res.parts)
        r, proj = res.next, res.projections
        layers.append(r)
    modes_df = (
        pd.concat(modes, ignore_index=True)
        if modes
        else mcec.fit_modes(np.zeros((0, 2), np.int64), np.zeros((0, 1)), np.zeros((0, 1), int), params.rad, 1)
    )
    return layers, pd.concat(parts, ignore_index=True), modes_df, statuses


# ------------------------------------------------------------------------------------------ tables
def _list_array(values: np.ndarray, counts: np.ndarray, typ) -> pa.Array:
    offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int32)
    return pa.ListArray.from_arrays(pa.array(offsets), pa.array(values, type=typ))


def realisations_table(r: Realisations, layer: int, with_support: bool = False) -> pa.Table:
    """R^l as an Arrow table (docs/chop-format.md, realisations.parquet)."""
    ch = r.children
    mask = ch >= 0
    cols = {
        "layer": pa.array(np.full(len(r), layer, np.int32)),
        "rid": pa.array(np.arange(len(r), dtype=np.int64)),
        "image": pa.array(r.image.astype(np.int64)),
        "x": pa.array(r.x.astype(np.int32)),
        "y": pa.array(r.y.astype(np.int32)),
        "x_img": pa.array(r.x_img.astype(np.float32)),
        "y_img": pa.array(r.y_img.astype(np.float32)),
        "part": pa.array(r.part.astype(np.int32)),
        "label": pa.array(r.label.astype(np.int32)),
        "children": _list_array(ch[mask], mask.sum(1), pa.int64()),
    }
    if with_support:
        s = r.support.tocsr()
        s.sort_indices()
        cols["support"] = _list_array(s.indices.astype(np.int64), np.diff(s.indptr), pa.int64())
    return pa.table(cols)


def realisations_from_table(t: pa.Table | pd.DataFrame, max_size: int, n1: int | None = None) -> Realisations:
    """Inverse of `realisations_table` (with the support column); layer-1 rows give identity supports."""
    if isinstance(t, pd.DataFrame):
        t = pa.Table.from_pandas(t, preserve_index=False)
    n = t.num_rows
    col = lambda k, dt: t.column(k).to_numpy().astype(dt)  # noqa: E731
    ch_arr = t.column("children").combine_chunks()
    off = ch_arr.offsets.to_numpy()
    vals = ch_arr.values.to_numpy()
    ch = np.full((n, max_size), -1, np.int64)
    lens = np.diff(off)
    ch[np.repeat(np.arange(n), lens), np.arange(len(vals)) - np.repeat(off[:-1], lens)] = vals
    if "support" in t.column_names:
        s = t.column("support").combine_chunks()
        so = s.offsets.to_numpy()
        sv = s.values.to_numpy()
        width = n1 if n1 is not None else (int(sv.max()) + 1 if len(sv) else 0)
        sup = sparse.csr_matrix((np.ones(len(sv), np.float32), sv, so), shape=(n, width))
    else:
        sup = sparse.identity(n, np.float32, format="csr")
    return Realisations(
        col("image", np.int64),
        col("x", np.int64),
        col("y", np.int64),
        col("x_img", np.float64),
        col("y_img", np.float64),
        col("part", np.int64),
        col("label", np.int64),
        ch,
        sup,
    )
