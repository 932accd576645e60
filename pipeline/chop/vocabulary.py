"""The vocabulary Omega as tables and pictures (thesis Section 3.1, Figure 3.1; docs/chop-format.md).

Schemas of every CHOP table, the layer-1 part rows, assembly of the per-layer mining outputs into
`vocabulary/{parts,modes,realisations,or_groups}.parquet`, and the per-layer pictures: each part's mean-shape
projection (Section 3.3.5) drawn with the Gabor visualisation filters of Figure 3.5.
"""

from __future__ import annotations

import cv2
import numpy as np
import pandas as pd
import pyarrow as pa

from pipeline.chop import features, grouping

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
