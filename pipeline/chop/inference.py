"""Inference of a learned CHOP vocabulary in images (thesis Section 3.2.2, Algorithm 2).

Layer by layer: build the image graphs of R^l (Eq. 3.1), label their edges with the LEARNED modes M^l (nearest
mode by Mahalanobis distance, Section 3.3.2), find the instances of every part of P^{l+1} by the same star matcher
as learning (Section 3.3.3), place them at the mean of their nodes, downsample and max-pool with the same seeded
draw (Section 3.3.6), and go on until a layer has no parts or no realisations. All images of a batch go through
together. Since learning builds R^{l+1} with the same functions (`pipeline.chop.layers.next_layer`), inference on the
training images reproduces learning's realisations exactly; `agreement` checks that on a dataset.

Around `infer`: per-image timing the way Section 3.4.1 reports it ("the average time of full inference on a test
image", layer-1 extraction included: `timed`, `infer_time`), realisations per split and layer (`summary`), and the
labelled edges of the top layer, which the spectral descriptors of Eq. 3.6 need (`top_layer_edges`).
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np
import pandas as pd
import pyarrow as pa

from pipeline.chop import features, graphs, layers, mcec, mining
from pipeline.chop.vocabulary import Vocabulary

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

AGREEMENT_KEY = ["layer", "image", "x", "y", "part", "label"]  # a realisation whatever its rid


def infer(layer1: pd.DataFrame, vocab: Vocabulary, *, image_ids=None, return_edges: bool = False, log=None):
    """Algorithm 2 on a batch of images.

    layer1: layer-1 realisations (columns image, x, y, part), e.g. rows of layer1.parquet or
    `features.extract(...)`. image_ids: optional subset of images to keep (others dropped); an image with no
    features simply has no rows. Returns a DataFrame with the columns of realisations.parquet for every layer
    (rids per layer follow the canonical order (image, label, y, x), as in learning); with return_edges also the
    labelled image-graph edges (layer, image, src, dst, edge_label) of every layer that was matched."""
    df = layer1
    if image_ids is not None:
        df = df[df["image"].isin(np.asarray(image_ids))]
    params = vocab.params
    r = layers.layer1_realisations(df[["image", "x", "y", "part"]])
    tables = [layers.realisations_table(r, 1)]
    edges = []
    for layer in range(1, vocab.n_layers):
        parts, labels = vocab.layer_parts(layer + 1)
        if not parts or len(r) == 0:
            break
        src, dst, e = layers.label_graph(r, vocab.mode_table(layer), params.rad)
        if return_edges:
            edges.append(
                pd.DataFrame(
                    {
                        "layer": np.full(len(src), layer, np.int32),
                        "image": r.image[src],
                        "src": src,
                        "dst": dst,
                        "edge_label": e,
                    }
                )
            )
        g = mining.build_index(r.label, r.x, r.y, src, dst, e, params.c0)
        r = layers.next_layer(r, g, parts, labels, params, layer)
        if log:
            log.info("inference layer %d: %d realisations", layer + 1, len(r))
        if len(r) == 0:
            break
        tables.append(layers.realisations_table(r, layer + 1))
    out = pa.concat_tables(tables).to_pandas()
    if return_edges:
        cols = {"layer": np.int32, "image": np.int64, "src": np.int64, "dst": np.int64, "edge_label": np.int32}
        ed = (
            pd.concat(edges, ignore_index=True)
            if edges
            else pd.DataFrame({k: np.array([], t) for k, t in cols.items()})
        )
        return out, ed
    return out


def timed(images: np.ndarray, ids: Sequence[int], split: Sequence[str], vocab: Vocabulary) -> pd.DataFrame:
    """Algorithm 2 on each image alone (extraction + inference), wall-clock per image, as TIMING_SCHEMA rows:
    "the average time of full inference on a test image" of Section 3.4.1, layer-1 extraction included."""
    rows = []
    for img, i, s in zip(images, ids, split):
        t0 = time.perf_counter()
        l1 = features.extract_with(img[None], [i], vocab.params)
        t1 = time.perf_counter()
        real = infer(l1, vocab, image_ids=[int(i)])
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


def infer_time(vocab: Vocabulary, images: np.ndarray) -> float:
    """Seconds to run Algorithm 2 (extraction included) on each of `images` one at a time (growth, 3.4.1)."""
    ids = np.arange(len(images))
    return float(timed(images, ids, ["test"] * len(images), vocab).total_ms.sum() / 1e3)


def timing_notes(timing: pd.DataFrame) -> list[str]:
    """One sentence on a `timed` table (mean, extraction, layers 2+, median), none for an empty one."""
    if not len(timing):
        return []
    return [
        f"Per-image inference ({len(timing)} test images, one at a time, 1 thread): "
        f"mean {timing.total_ms.mean():.2f} ms (extraction {timing.extract_ms.mean():.2f} ms, "
        f"layers 2+ {timing.infer_ms.mean():.2f} ms), median {timing.total_ms.median():.2f} ms."
    ]


def summary(real: pd.DataFrame, image_split: pd.Series) -> pd.DataFrame:
    """Realisations per (split, layer): total, images with at least one, mean per image (all images counted)."""
    df = real.assign(split=real.image.map(image_split))
    n_images = image_split.value_counts()
    g = df.groupby(["split", "layer"]).agg(realisations=("rid", "size"), images_with_any=("image", "nunique"))
    g = g.reset_index()
    g["images"] = g.split.map(n_images).astype(np.int64)
    g["mean_per_image"] = g.realisations / g.images
    return g[SUMMARY_SCHEMA.names]


def top_layer_edges(real: pd.DataFrame, edges: pd.DataFrame, vocab: Vocabulary) -> pd.DataFrame:
    """Labelled image-graph edges of the top inferred layer, which `infer` does not return (no parts above it).

    Learning fits that layer's modes before it finds no compressing candidate (Algorithm 1, steps 3-5), so its
    edges get labels from the learned M^L like every other layer's; the spectral descriptors (Eq. 3.6) of the top
    layer need them. Empty when the layer already has edges or no modes. Columns as `infer`'s edges.
    """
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
    same training images, compared by AGREEMENT_KEY (image, x, y, part, label) since rids depend on which
    images ran."""
    key = AGREEMENT_KEY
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
