"""Inference of a learned CHOP vocabulary in images (thesis Section 3.2.2, Algorithm 2).

Layer by layer: build the image graphs of R^l (Eq. 3.1), label their edges with the LEARNED modes M^l (nearest
mode by Mahalanobis distance, Section 3.3.2), find the instances of every part of P^{l+1} by the same star matcher
as learning (Section 3.3.3), place them at the mean of their nodes, downsample and max-pool with the same seeded
draw (Section 3.3.6), and go on until a layer has no parts or no realisations. All images of a batch go through
together. Since learning builds R^{l+1} with the same functions (`pipeline.chop.layers.next_layer`), inference on the
training images reproduces learning's realisations exactly.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from pipeline.chop import layers as chop
from pipeline.chop import mcec, mining


@dataclass
class Vocabulary:
    """Omega as tables (docs/chop-format.md): parts of every layer, modes of every layer, learning params."""

    parts: pd.DataFrame
    modes: pd.DataFrame
    params: chop.Params
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    def mode_table(self, layer: int) -> mcec.ModeTable:
        """Edge-label lookup of one layer's modes, built once per vocabulary (per-image inference reuses it)."""
        key = ("modes", layer)
        if key not in self._cache:
            self._cache[key] = mcec.ModeTable.from_modes(self.modes[self.modes["layer"] == layer], self.params.rad)
        return self._cache[key]

    def __post_init__(self):
        if not isinstance(self.params, chop.Params):  # a mapping or a JSON string of the learning parameters
            p = json.loads(self.params) if isinstance(self.params, str) else dict(self.params)
            self.params = chop.Params.from_dict(p)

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
    meta = pq.read_schema(folder / "parts.parquet").metadata or {}
    raw = json.loads(meta.get(b"pipeline.chop_params", b"{}"))  # written by pipeline.core.io.write_parquet
    params = chop.Params.from_dict(json.loads(raw) if isinstance(raw, str) else raw)
    parts = pq.read_table(folder / "parts.parquet").to_pandas()
    modes = pq.read_table(folder / "modes.parquet").to_pandas()
    return Vocabulary(parts, modes, params)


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
    r = chop.layer1_realisations(df[["image", "x", "y", "part"]])
    tables = [chop.realisations_table(r, 1)]
    edges = []
    for layer in range(1, vocab.n_layers):
        parts, labels = vocab.layer_parts(layer + 1)
        if not parts or len(r) == 0:
            break
        src, dst, e = chop.label_graph(r, vocab.mode_table(layer), params.rad)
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
        r = chop.next_layer(r, g, parts, labels, params, layer)
        if log:
            log.info("inference layer %d: %d realisations", layer + 1, len(r))
        if len(r) == 0:
            break
        tables.append(chop.realisations_table(r, layer + 1))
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
