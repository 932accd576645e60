"""Test inference with a learned vocabulary, timed (thesis Section 3.2.2, Algorithm 2; Section 3.4.1's timing).

The core of Algorithm 2 is `pipeline.chop.inference.infer` (issue 3: same graph, edge-labelling, matching and pooling
code as learning). This module runs it over a dataset's images, times it one image at a time the way the
thesis reports it ("the average time of full inference on a test image", layer-1 extraction included), and
summarises realisations per layer.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa

LAYER1_KEYS = ("theta", "filter_size", "filter_sigma", "nms_radius", "threshold")

TIMING_SCHEMA = pa.schema(
    [
        ("image", pa.int64()),
        ("split", pa.string()),
        ("n_layer1", pa.int32()),
        ("top_layer", pa.int32()),  # highest layer with a realisation (1 when nothing above layer 1 was found)
        ("n_top", pa.int32()),
        ("extract_ms", pa.float64()),
        ("infer_ms", pa.float64()),
        ("total_ms", pa.float64()),
    ]
)

SUMMARY_SCHEMA = pa.schema(
    [
        ("split", pa.string()),
        ("layer", pa.int32()),
        ("realisations", pa.int64()),
        ("images_with_any", pa.int64()),
        ("images", pa.int64()),
        ("mean_per_image", pa.float64()),
    ]
)


def params_dict(params: Any) -> dict[str, Any]:
    """A vocabulary's learning parameters as a dict (a dataclass, a JSON string or a mapping)."""
    if isinstance(params, Mapping):
        return dict(params)
    if isinstance(params, str):
        import json

        return json.loads(params)
    from dataclasses import asdict, is_dataclass

    if is_dataclass(params):
        return asdict(params)
    return dict(vars(params))


def layer1_kwargs(params: Any) -> dict[str, Any]:
    """The feature-extraction arguments learning used (Section 3.3.1), so test images get the same layer 1."""
    p = params_dict(params)
    return {k: p[k] for k in LAYER1_KEYS if k in p}


def extract(images: np.ndarray, ids: Sequence[int], params: Any) -> pd.DataFrame:
    from pipeline.chop import features

    return features.extract(
        np.asarray(images, dtype=np.uint8), np.asarray(ids, dtype=np.int64), **layer1_kwargs(params)
    )


def timed(images: np.ndarray, ids: Sequence[int], split: Sequence[str], vocab: Any) -> pd.DataFrame:
    """Algorithm 2 on each image alone (extraction + inference), wall-clock per image, as TIMING_SCHEMA rows."""
    from pipeline.chop import inference

    rows = []
    for img, i, s in zip(images, ids, split):
        t0 = time.perf_counter()
        l1 = extract(img[None], [i], vocab.params)
        t1 = time.perf_counter()
        real = inference.infer(l1, vocab, image_ids=[int(i)])
        t2 = time.perf_counter()
        top = int(real.layer.max()) if len(real) else 1
        rows.append(
            (
                int(i),
                s,
                len(l1),
                top,
                int((real.layer == top).sum()) if len(real) else 0,
                1e3 * (t1 - t0),
                1e3 * (t2 - t1),
                1e3 * (t2 - t0),
            )
        )
    return pd.DataFrame(rows, columns=TIMING_SCHEMA.names)


def infer_time(vocab: Any, images: np.ndarray) -> float:
    """Seconds to run Algorithm 2 (extraction included) on each of `images` one at a time (growth, 3.4.1)."""
    ids = np.arange(len(images))
    return float(timed(images, ids, ["test"] * len(images), vocab).total_ms.sum() / 1e3)


def summary(real: pd.DataFrame, image_split: pd.Series) -> pd.DataFrame:
    """Realisations per (split, layer): total, images with at least one, mean per image (all images counted)."""
    df = real.assign(split=real.image.map(image_split))
    n_images = image_split.value_counts()
    g = df.groupby(["split", "layer"]).agg(realisations=("rid", "size"), images_with_any=("image", "nunique"))
    g = g.reset_index()
    g["images"] = g.split.map(n_images).astype(np.int64)
    g["mean_per_image"] = g.realisations / g.images
    return g[SUMMARY_SCHEMA.names]


def learn_vocabulary(images: np.ndarray, params: Any, log=None):
    """Algorithm 1 in memory on `images` (ids 0..N-1), for the growth and OR experiments (3.4.1-3.4.4).

    Returns (parts table, Vocabulary usable by `pipeline.chop.inference.infer`, per-layer status dicts).
    """
    from pipeline.chop import inference
    from pipeline.chop import layers as chop

    l1 = extract(images, np.arange(len(images)), params)
    _layers, parts, modes, statuses = chop.learn(l1, params, log)
    return parts, inference.Vocabulary(parts, modes, params), statuses


def combine_shapes(tables: Sequence[tuple[pd.DataFrame, np.ndarray]]) -> tuple[pd.DataFrame, np.ndarray]:
    """Concatenate shape datasets (e.g. animals, then object silhouettes) into one, resized to the first's size.

    Labels are renumbered by class name in order of appearance; extra columns (object_id, ...) are kept.
    """
    import cv2

    metas, imgs = [], []
    size = tables[0][1].shape[1:]
    for meta, images in tables:
        if images.shape[1:] != size:
            images = np.stack([cv2.resize(i, size[::-1], interpolation=cv2.INTER_AREA) for i in images])
        metas.append(meta)
        imgs.append(images)
    meta = pd.concat(metas, ignore_index=True)
    order = {c: i for i, c in enumerate(dict.fromkeys(meta.class_name))}
    meta["label"] = meta.class_name.map(order).astype(np.int32)
    return meta, np.concatenate(imgs)


def top_layer_edges(real: pd.DataFrame, edges: pd.DataFrame, vocab: Any) -> pd.DataFrame:
    """Labelled image-graph edges of the top inferred layer, which `infer` does not return (no parts above it).

    Learning fits that layer's modes before it finds no compressing candidate (Algorithm 1, steps 3-5), so its
    edges get labels from the learned M^L like every other layer's; the spectral descriptors (Eq. 3.6) of the top
    layer need them. Empty when the layer already has edges or no modes. Columns as `infer`'s edges.
    """
    from pipeline.chop import graphs, mcec

    cols = {"layer": np.int32, "image": np.int64, "src": np.int64, "dst": np.int64, "edge_label": np.int32}
    empty = pd.DataFrame({k: np.array([], t) for k, t in cols.items()})
    if real.empty:
        return empty
    top = int(real.layer.max())
    modes = vocab.modes[vocab.modes.layer == top]
    if (edges.layer == top).any() or modes.empty:
        return empty
    r = real[real.layer == top].sort_values("rid")
    img, x, y, lab = (r[c].to_numpy(np.int64) for c in ("image", "x", "y", "label"))
    src, dst = graphs.build_edges(img, x, y, vocab.params.rad)
    e = mcec.edge_labels(modes, lab[src], lab[dst], x[dst] - x[src], y[dst] - y[src], vocab.params.rad)
    rid = r.rid.to_numpy(np.int64)
    out = pd.DataFrame(
        {
            "layer": np.full(len(src), top, np.int32),
            "image": img[src],
            "src": rid[src],
            "dst": rid[dst],
            "edge_label": e.astype(np.int32),
        }
    )
    return out[out.edge_label >= 0].reset_index(drop=True)


def agreement(inferred: pd.DataFrame, learned: pd.DataFrame) -> pd.DataFrame:
    """Per layer: how many of learning's realisations (realisations.parquet) inference found again on the
    same training images, compared by (image, x, y, part, label) since rids depend on which images ran."""
    key = ["layer", "image", "x", "y", "part", "label"]
    train = inferred[inferred.image.isin(learned.image.unique())]
    both = learned[key].merge(train[key].drop_duplicates(), on=key, how="inner")
    out = (
        pd.DataFrame(
            {
                "learned": learned.groupby("layer").size(),
                "inferred": train.groupby("layer").size(),
                "matched": both.groupby("layer").size(),
            }
        )
        .fillna(0)
        .astype(np.int64)
    )
    out["reproduced"] = (out.learned == out.inferred) & (out.learned == out.matched)
    return out.rename_axis("layer").reset_index()
