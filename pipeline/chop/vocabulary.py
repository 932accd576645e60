"""The vocabulary Omega as tables and pictures (thesis Section 3.1, Figure 3.1; docs/chop-format.md).

Schemas of every CHOP table; the layer-1 tables of a shape dataset (Section 3.3.1); the layer-1 part rows;
`Vocabulary`, Omega in memory as Algorithm 2 uses it, read back from `vocabulary/` or learned in memory by
Algorithm 1; assembly of the per-layer mining outputs into `vocabulary/{parts,modes,realisations,or_groups}.parquet`
and its summary; and the per-layer pictures: each part's mean-shape projection (Section 3.3.5) drawn with the
Gabor visualisation filters of Figure 3.5.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
import pyarrow as pa

from pipeline.chop import features, grouping, layers, mcec
from pipeline.core.formats import read_parquet, read_table

LAYER1_SCHEMA = pa.schema(
    [
        ("image", pa.int64()),
        ("split", pa.string()),
        ("x", pa.int32()),
        ("y", pa.int32()),
        ("part", pa.int32()),
        ("response", pa.float32()),
    ]
)
IMAGES_SCHEMA = pa.schema(
    [
        ("image", pa.int64()),
        ("split", pa.string()),
        ("label", pa.int32()),
        ("height", pa.int32()),
        ("width", pa.int32()),
        ("n_features", pa.int32()),
    ]
)
PARTS_SCHEMA = pa.schema(
    [
        ("layer", pa.int32()),
        ("part", pa.int32()),
        ("label", pa.int32()),
        ("centre", pa.int32()),
        ("node_labels", pa.list_(pa.int32())),
        ("edge_labels", pa.list_(pa.int32())),
        ("n_nodes", pa.int32()),
        ("frequency", pa.int64()),
        ("n_realisations", pa.int64()),
        ("value", pa.float64()),
        ("selection_value", pa.float64()),
    ]
)
LAYER_PARTS_SCHEMA = PARTS_SCHEMA.append(pa.field("descriptor", pa.list_(pa.float32())))
MODES_SCHEMA = pa.schema(
    [
        ("layer", pa.int32()),
        ("centre", pa.int32()),
        ("node", pa.int32()),
        ("mode", pa.int32()),
        ("mu_x", pa.float64()),
        ("mu_y", pa.float64()),
        ("cov_xx", pa.float64()),
        ("cov_xy", pa.float64()),
        ("cov_yy", pa.float64()),
        ("weight", pa.int64()),
    ]
)
REALISATIONS_SCHEMA = pa.schema(
    [
        ("layer", pa.int32()),
        ("rid", pa.int64()),
        ("image", pa.int64()),
        ("x", pa.int32()),
        ("y", pa.int32()),
        ("x_img", pa.float32()),
        ("y_img", pa.float32()),
        ("part", pa.int32()),
        ("label", pa.int32()),
        ("children", pa.list_(pa.int64())),
    ]
)
LAYER_REALISATIONS_SCHEMA = REALISATIONS_SCHEMA.append(pa.field("support", pa.list_(pa.int64())))
OR_GROUPS_SCHEMA = pa.schema(
    [("layer", pa.int32()), ("part", pa.int32()), ("label", pa.int32()), ("descriptor", pa.list_(pa.float32()))]
)
PROJECTIONS_SCHEMA = pa.schema([("label", pa.int32()), ("x", pa.float64()), ("y", pa.float64()), ("part", pa.int32())])


def table(df: pd.DataFrame, schema: pa.Schema) -> pa.Table:
    """A DataFrame as an Arrow table of `schema` (an empty frame's list columns would not convert)."""
    if len(df) == 0:
        return schema.empty_table()
    return pa.Table.from_pandas(df[schema.names], schema=schema, preserve_index=False)


def layer1_tables(meta: pd.DataFrame, images: np.ndarray, params) -> tuple[pd.DataFrame, pd.DataFrame]:
    """layer1.parquet (LAYER1_SCHEMA) and layer1_images.parquet (IMAGES_SCHEMA) of a shape dataset: the layer-1
    realisations of every image (Section 3.3.1) and one row per image, an image without edges included."""
    feats = features.extract_with(images, meta["id"].to_numpy(), params)
    feats.insert(1, "split", feats["image"].map(meta.set_index("id")["split"]).astype(str))
    counts = feats.groupby("image").size()
    index = pd.DataFrame(
        {
            "image": meta["id"].to_numpy(np.int64),
            "split": meta["split"].astype(str),
            "label": meta["label"].to_numpy(np.int32),
            "height": meta["height"].to_numpy(np.int32),
            "width": meta["width"].to_numpy(np.int32),
            "n_features": meta["id"].map(counts).fillna(0).to_numpy(np.int32),
        }
    )
    return feats, index


def layer1_parts(realisation_parts: np.ndarray, theta: int) -> pd.DataFrame:
    """The theta layer-1 parts (Section 3.1: empty graph descriptions)."""
    counts = np.bincount(np.asarray(realisation_parts, np.int64), minlength=theta)[:theta]
    return pd.DataFrame(
        {
            "layer": np.ones(theta, np.int32),
            "part": np.arange(theta, dtype=np.int32),
            "label": np.arange(theta, dtype=np.int32),
            "centre": np.full(theta, -1, np.int32),
            "node_labels": [[] for _ in range(theta)],
            "edge_labels": [[] for _ in range(theta)],
            "n_nodes": np.ones(theta, np.int32),
            "frequency": counts.astype(np.int64),
            "n_realisations": counts.astype(np.int64),
            "value": np.full(theta, np.nan),
            "selection_value": np.full(theta, np.nan),
        }
    )


@dataclass
class Vocabulary:
    """Omega as tables (docs/chop-format.md): parts of every layer, modes of every layer, learning params."""

    parts: pd.DataFrame
    modes: pd.DataFrame
    params: layers.Params
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    def mode_table(self, layer: int) -> mcec.ModeTable:
        """Edge-label lookup of one layer's modes, built once per vocabulary (per-image inference reuses it)."""
        key = ("modes", layer)
        if key not in self._cache:
            self._cache[key] = mcec.ModeTable.from_modes(self.modes[self.modes["layer"] == layer], self.params.rad)
        return self._cache[key]

    def __post_init__(self):
        if not isinstance(self.params, layers.Params):  # a mapping or a JSON string of the learning parameters
            p = json.loads(self.params) if isinstance(self.params, str) else dict(self.params)
            self.params = layers.Params.from_dict(p)

    @property
    def n_layers(self) -> int:
        return int(self.parts["layer"].max()) if len(self.parts) else 0

    def layer_parts(self, layer: int) -> tuple[list[tuple[int, tuple]], np.ndarray]:
        """Parts of `layer` as (centre label, sorted pair ids) and their labels, in part order (cached)."""
        if ("parts", layer) in self._cache:
            return self._cache[("parts", layer)]
        self._cache[("parts", layer)] = self._layer_parts(layer)
        return self._cache[("parts", layer)]

    def _layer_parts(self, layer: int):
        p = self.parts[self.parts["layer"] == layer].sort_values("part")
        c0 = self.params.c0
        parts = [
            (int(c), tuple(sorted(int(n) * c0 + int(e) for n, e in zip(nl, el))))
            for c, nl, el in zip(p["centre"], p["node_labels"], p["edge_labels"])
        ]
        return parts, p["label"].to_numpy(np.int64)


def load_vocabulary(folder: str | Path) -> Vocabulary:
    """Read `results/chop/{dataset}/vocabulary/` (parts.parquet carries the learning parameters as metadata)."""
    folder = Path(folder)
    # checked (pipeline.core.formats.read_table): a damaged table raises before a row or its metadata is used
    table = read_table(folder / "parts.parquet")
    meta = table.schema.metadata or {}
    raw = json.loads(meta.get(b"pipeline.chop_params", b"{}"))  # written by pipeline.core.formats.write_parquet
    params = layers.Params.from_dict(json.loads(raw) if isinstance(raw, str) else raw)
    parts = table.to_pandas()
    modes = read_parquet(folder / "modes.parquet")
    return Vocabulary(parts, modes, params)


def learn_vocabulary(images: np.ndarray, params: layers.Params, log=None):
    """Algorithm 1 in memory on `images` (ids 0..N-1), for the growth and OR experiments (3.4.1-3.4.4).

    Returns (parts table, Vocabulary usable by `pipeline.chop.inference.infer`, per-layer status dicts).
    """
    l1 = features.extract_with(images, np.arange(len(images)), params)
    _layers, parts, modes, statuses = layers.learn(l1, params, log)
    return parts, Vocabulary(parts, modes, params), statuses


def layer_tables(res: layers.LayerResult, nxt: layers.Realisations, layer: int) -> dict:
    """What one `mine_layer` job writes for step `layer` of Algorithm 1, as {output: (data, schema or None)}:
    the modes M^layer, the new parts P^{layer+1} with their descriptors, R^{layer+1} with supports (`nxt`, empty
    when learning stopped) and the mean-shape projections of the new labels."""
    return {
        "modes": (table(res.modes, MODES_SCHEMA), None),
        "parts": (table(res.parts, LAYER_PARTS_SCHEMA), None),
        "realisations": (layers.realisations_table(nxt, layer + 1, True), LAYER_REALISATIONS_SCHEMA),
        "projections": (projections_frame(res.projections), PROJECTIONS_SCHEMA),
    }


def assemble(
    layer1: pd.DataFrame,
    mined_parts: Sequence[pd.DataFrame],
    modes: Sequence[pd.DataFrame],
    realisations: Sequence[pd.DataFrame],
    theta: int,
) -> dict[str, pa.Table]:
    """Omega from the per-layer mining outputs (Algorithm 1 run as one `mine_layer` job per layer).

    layer1: layer1.parquet (its train rows are R^1); mined_parts, modes, realisations: every layer's
    parts.parquet, modes.parquet and realisations.parquet in layer order. Returns the tables of
    `vocabulary/`: parts (PARTS_SCHEMA, the theta layer-1 parts first), modes (MODES_SCHEMA), realisations
    (REALISATIONS_SCHEMA, without supports) and or_groups (OR_GROUPS_SCHEMA, the shape-context descriptors).
    """
    r1 = layers.layer1_realisations(layer1[layer1.split == "train"])
    mined = [m for m in mined_parts if len(m)]
    parts = pd.concat([layer1_parts(r1.part, theta)] + [m.drop(columns="descriptor") for m in mined], ignore_index=True)
    or_groups = pd.concat([m[OR_GROUPS_SCHEMA.names] for m in mined], ignore_index=True) if mined else pd.DataFrame()
    modes_df = pd.concat(list(modes), ignore_index=True)
    reals = [layers.realisations_table(r1, 1)] + [
        pa.Table.from_pandas(r.drop(columns="support"), preserve_index=False) for r in realisations
    ]
    return {
        "parts": table(parts, PARTS_SCHEMA),
        "modes": table(modes_df, MODES_SCHEMA),
        "realisations": pa.concat_tables([t.cast(REALISATIONS_SCHEMA) for t in reals]),
        "or_groups": table(or_groups, OR_GROUPS_SCHEMA),
    }


def summary(dataset: str, parts: pd.DataFrame | pa.Table, status: Sequence[dict], params: layers.Params) -> list[str]:
    """summary.md of a vocabulary as lines: parts and realisations per layer, mining time, why learning stopped.

    parts: the assembled parts table (a DataFrame or `assemble`'s Arrow table); status: every layer's status.json."""
    parts = parts.to_pandas() if isinstance(parts, pa.Table) else parts
    per_layer = parts.groupby("layer").agg(parts=("part", "size"), realisations=("n_realisations", "sum"))
    lines = [
        f"# CHOP vocabulary of {dataset}",
        "",
        f"{len(per_layer)} layers; parameters: `{json.dumps(asdict(params))}`",
        "",
        "| layer | parts | realisations | mining seconds (this layer -> next) |",
        "| --- | --- | --- | --- |",
    ]
    for layer, row in per_layer.iterrows():
        sec = next((sum(s.get("seconds", {}).values()) for s in status if s["layer"] == layer), float("nan"))
        lines.append(f"| {layer} | {row.parts} | {row.realisations} | {sec:.2f} |")
    return lines + ["", f"Stopped: {status[-1].get('reason')}"]


def projections_frame(proj: dict[int, np.ndarray]) -> pd.DataFrame:
    rows = [(lab, p) for lab, p in sorted(proj.items())]
    if not rows:
        return pd.DataFrame(
            {"label": np.array([], np.int32), "x": np.array([]), "y": np.array([]), "part": np.array([], np.int32)}
        )
    return pd.DataFrame(
        {
            "label": np.concatenate([np.full(len(p), lab, np.int32) for lab, p in rows]),
            "x": np.concatenate([p[:, 0] for _, p in rows]),
            "y": np.concatenate([p[:, 1] for _, p in rows]),
            "part": np.concatenate([p[:, 2] for _, p in rows]).astype(np.int32),
        }
    )


def projections_from_frame(df: pd.DataFrame) -> dict[int, np.ndarray]:
    out = {}
    for lab, sub in df.groupby("label", sort=True):  # loop over labels
        out[int(lab)] = sub[["x", "y", "part"]].to_numpy(np.float64)
    return out


def all_projections(parts: pd.DataFrame, modes: pd.DataFrame, theta: int, c0: int, downsampling: float):
    """Mean-shape projections of every part of every layer: {layer: [points per part (x, y, orientation)]}."""
    by_label = grouping.layer1_projections(theta)
    out = {1: [by_label[i] for i in range(theta)]}
    for layer in range(2, int(parts["layer"].max()) + 1 if len(parts) else 1):
        p = parts[parts["layer"] == layer].sort_values("part")
        spec = [
            (int(c), tuple(int(n) * c0 + int(e) for n, e in zip(nl, el)))
            for c, nl, el in zip(p["centre"], p["node_labels"], p["edge_labels"])
        ]
        proj = grouping.project_parts(
            spec, by_label, modes[modes["layer"] == layer - 1], c0, (1.0 / downsampling) ** (layer - 2)
        )
        out[layer] = proj
        nxt = {}
        for lab, pts in zip(p["label"], proj):
            nxt.setdefault(int(lab), pts)
        by_label = nxt
    return out


def render_part(points: np.ndarray, theta: int, size: int = 11, pad: int = 6) -> np.ndarray:
    """Splat a Gabor visualisation filter (Figure 3.5) at every projected layer-1 point; float image in [0, 1]."""
    kern = features.gabor_filters(theta, size)
    xy = np.round(points[:, :2] - points[:, :2].min(0)).astype(int) + pad + size // 2
    h, w = xy[:, 1].max() + pad + size, xy[:, 0].max() + pad + size
    img = np.zeros((h + size, w + size))
    half = size // 2
    for i in range(theta):  # per orientation: splat by sparse accumulation, then one convolution
        sel = points[:, 2].astype(int) == i
        if not sel.any():
            continue
        acc = np.zeros_like(img)
        np.add.at(acc, (xy[sel, 1], xy[sel, 0]), 1.0)
        img += cv2.filter2D(acc, -1, kern[i], borderType=cv2.BORDER_CONSTANT)
    img = img[half:, half:]
    return img / max(img.max(), 1e-9)


def draw_layer(projections: list[np.ndarray], theta: int, layer: int, title: str, max_parts: int = 100):
    """Figure 3.1 style: the layer's parts (best first) on a grid, drawn with the visualisation filters."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = max(1, min(len(projections), max_parts))
    cols = int(np.ceil(np.sqrt(n)))
    rows = int(np.ceil(n / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(1.3 * cols, 1.3 * rows + 0.4), squeeze=False)
    for ax in axes.ravel():
        ax.axis("off")
    for i, pts in enumerate(projections[:max_parts]):
        ax = axes.ravel()[i]
        ax.imshow(render_part(pts, theta), cmap="gray_r", interpolation="nearest")
        ax.set_title(str(i), fontsize=6)
    fig.suptitle(f"{title}: layer {layer} ({len(projections)} parts)", fontsize=9)
    return fig
