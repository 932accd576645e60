"""The classification descriptor of CHOP realisations (thesis Section 3.5, 3.5.1; invariance frames after [158]).

Section 3.5 classifies from a "bag of parts" of the hierarchy; 3.5.1 aims at "a scale, rotation and translation
invariant representation", and [158] embeds parts in shape subspaces with different invariance properties. The
implementable counterpart here keeps the hierarchy's geometry as a spatial pyramid of part histograms, computed in
several frames of reference:

- `raw`: image coordinates, cells over the image (no invariance).
- `translation`: coordinates relative to the centroid of the image's layer-1 configuration, cells over one image
  width around it (invariant to translation).
- `scale`: the same divided by the configuration's RMS radius, cells over [-box, box] RMS units (translation and
  scale).
- `rotation`: the scale frame turned by the configuration's principal axis, the axis' sign fixed by the third
  moment along it (Kendall/Procrustes normalisation of the layer-1 configuration: centroid, size, orientation).
  Layer-1 parts are orientation bins (Section 3.3.1), so their labels are turned with the frame: the orientation
  a = part * pi / theta becomes a - phi, split linearly between its two nearest bins. Higher-layer parts have no
  orientation label to turn; only their positions rotate (config `rotation_layers` says which layers enter).

Every (frame, layer, pyramid level g, cell) histogram is a block: counts, square-rooted (Hellinger) and
L2-normalised per block, then multiplied by the layer's weight (layers above 2 are down-weighted: they are few
and noisy). No StandardScaler: it would undo the per-block normalisation. The blocks are kept apart
(`PyramidBlocks`) so that cross-validation inside a training split can choose the frames, grids and layer weights
cheaply (`assemble`). Eq. 3.6's eigenvalues stay with retrieval (Section 3.4.5), where the thesis uses them.

What this is not: [158] learns per-part distances (Euclidean, pre-shape, full and partial Procrustes) inside
inference; here the frames are fixed normalisations of the whole image's layer-1 configuration, not of each part.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
import scipy.sparse as sp

FRAMES = ("raw", "translation", "scale", "rotation")


@dataclass
class Frames:
    """Per-image frame of the layer-1 configuration: centroid (N, 2), RMS radius (N,), axis angle phi (N,)."""

    centre: np.ndarray
    scale: np.ndarray
    angle: np.ndarray


def image_frames(x: np.ndarray, y: np.ndarray, row: np.ndarray, n: int) -> Frames:
    """Centroid, RMS radius and principal-axis angle (sign by the third moment) of each image's points.

    Points (x[i], y[i]) belong to image row[i] in [0, n). The angle phi is the direction of the largest
    second moment, turned by pi when the third moment along it is negative, so a rotation of the points by alpha
    turns phi by alpha exactly (unless the configuration is isotropic or symmetric, where no frame is defined).
    Images without points get centre 0, scale 1, angle 0.
    """
    x, y = np.asarray(x, np.float64), np.asarray(y, np.float64)
    cnt = np.bincount(row, minlength=n).astype(np.float64)
    safe = np.maximum(cnt, 1.0)
    cx, cy = np.bincount(row, x, n) / safe, np.bincount(row, y, n) / safe
    dx, dy = x - cx[row], y - cy[row]
    sxx, syy, sxy = (np.bincount(row, v, n) / safe for v in (dx * dx, dy * dy, dx * dy))
    scale = np.sqrt(sxx + syy)
    scale = np.where(scale > 1e-12, scale, 1.0)
    phi = 0.5 * np.arctan2(2.0 * sxy, sxx - syy)
    along = dx * np.cos(phi)[row] + dy * np.sin(phi)[row]
    m3 = np.bincount(row, along**3, n)
    phi = np.where(m3 < 0, phi + np.pi, phi)
    return Frames(np.stack([cx, cy], 1), scale, np.mod(phi, 2 * np.pi))


def frame_coordinates(
    frame: str, x: np.ndarray, y: np.ndarray, row: np.ndarray, fr: Frames, image_size: tuple[int, int], box: float
) -> tuple[np.ndarray, np.ndarray]:
    """Positions mapped to [0, 1)^2 in `frame` (values outside are clipped to the border cells by the caller)."""
    h, w = image_size
    if frame == "raw":
        return x / w, y / h
    dx, dy = x - fr.centre[row, 0], y - fr.centre[row, 1]
    if frame == "translation":
        return dx / w + 0.5, dy / h + 0.5
    dx, dy = dx / fr.scale[row], dy / fr.scale[row]
    if frame == "rotation":
        c, s = np.cos(fr.angle[row]), np.sin(fr.angle[row])
        dx, dy = c * dx + s * dy, -s * dx + c * dy  # R(-phi)
    elif frame != "scale":
        raise ValueError(f"unknown frame {frame!r}; one of {FRAMES}")
    return dx / (2 * box) + 0.5, dy / (2 * box) + 0.5


@dataclass
class PyramidBlocks:
    """Normalised blocks, per (frame, layer, g) the nonzeros (row, column, value) of an (N, g*g*n_parts) matrix;
    rows follow `image_ids`. Kept as triplets so that one setting is one sparse matrix build (`assemble`)."""

    image_ids: np.ndarray
    blocks: dict[tuple[str, int, int], tuple[np.ndarray, np.ndarray, np.ndarray, int]] = field(default_factory=dict)

    def block(self, key: tuple[str, int, int]) -> sp.csr_matrix:
        r, c, v, width = self.blocks[key]
        return sp.csr_matrix((v, (r, c)), shape=(len(self.image_ids), width))

    def assemble(
        self, frames: Sequence[str], grid: Sequence[int], layer_weight: Mapping[int, float] | None = None
    ) -> sp.csr_matrix:
        """The descriptor of one setting: the chosen blocks, each times its layer's weight, side by side."""
        rows, cols, vals, off = [], [], [], 0
        for (f, layer, g), (r, c, v, width) in self.blocks.items():
            w = float((layer_weight or {}).get(layer, 1.0))
            if f in frames and g in grid and w > 0:
                rows.append(r)
                cols.append(c + off)
                vals.append(v * w)
                off += width
        n = len(self.image_ids)
        if not rows:
            return sp.csr_matrix((n, 0))
        return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, off))


def _normalised_block(row, col, val, n_cols, n_parts):
    """Summed counts per (row, col), square-rooted, L2-normalised per (row, cell of `n_parts` columns)."""
    key = row * n_cols + col
    uniq, inv = np.unique(key, return_inverse=True)
    v = np.sqrt(np.bincount(inv, val, len(uniq)))
    r, c = uniq // n_cols, uniq % n_cols
    blk = r * (n_cols // n_parts) + c // n_parts
    norm = np.sqrt(np.bincount(blk, v * v))
    return r, c, v / np.maximum(norm[blk], 1e-12)


def pyramid_blocks(
    realisations: pd.DataFrame,
    image_ids: Sequence[int],
    parts_per_layer: Mapping[int, int],
    image_size: tuple[int, int],
    frames: Sequence[str] = FRAMES,
    grids: Sequence[int] = (1, 2, 4, 7),
    rotation_layers: Sequence[int] = (1,),
    box: float = 2.0,
) -> PyramidBlocks:
    """Every (frame, layer, g) block of `image_ids` from inference realisations (layer, image, x_img, y_img, part).

    The frame of an image is that of its layer-1 realisations (`image_frames`); layer-1 parts are theta =
    parts_per_layer[1] orientation bins over pi, turned with the rotation frame (soft, two bins).
    """
    image_ids = np.asarray(image_ids, dtype=np.int64)
    n = len(image_ids)
    order = np.argsort(image_ids, kind="stable")
    img = realisations.image.to_numpy()
    pos = np.clip(np.searchsorted(image_ids, img, sorter=order), 0, max(n - 1, 0))
    found = (image_ids[order[pos]] == img) if n else np.zeros(len(img), bool)
    row_all = order[pos][found]
    lay_all = realisations.layer.to_numpy()[found]
    x_all = realisations.x_img.to_numpy(np.float64)[found]
    y_all = realisations.y_img.to_numpy(np.float64)[found]
    part_all = realisations.part.to_numpy().astype(np.int64)[found]
    l1 = lay_all == 1
    fr = image_frames(x_all[l1], y_all[l1], row_all[l1], n)
    theta = int(parts_per_layer.get(1, 1))
    out = PyramidBlocks(image_ids)
    for frame in frames:
        for layer, n_parts in sorted(parts_per_layer.items()):
            if frame == "rotation" and layer not in rotation_layers:
                continue
            sel = lay_all == layer
            row, part = row_all[sel], part_all[sel]
            weight = np.ones(len(row))
            u, v = frame_coordinates(frame, x_all[sel], y_all[sel], row, fr, image_size, box)
            if frame == "rotation" and layer == 1:
                b = np.mod(part - fr.angle[row] * theta / np.pi, theta)  # orientation bin in the turned frame
                lo = np.floor(b).astype(np.int64)
                frac = b - lo
                row, u, v = np.tile(row, 2), np.tile(u, 2), np.tile(v, 2)
                part = np.concatenate([lo % theta, (lo + 1) % theta])
                weight = np.concatenate([1.0 - frac, frac])
            for g in grids:
                cx = np.clip(np.floor(u * g), 0, g - 1).astype(np.int64)
                cy = np.clip(np.floor(v * g), 0, g - 1).astype(np.int64)
                width = g * g * int(n_parts)
                r, c, val = _normalised_block(row, (cy * g + cx) * n_parts + part, weight, width, int(n_parts))
                out.blocks[(frame, int(layer), int(g))] = (r, c, val, width)
    return out


def layer_weights(layers: Sequence[int], upper_weight: float) -> dict[int, float]:
    """Weight 1 for layers 1-2, `upper_weight` above (Section 3.5: the upper layers' parts are few and sparse)."""
    return {int(l): (1.0 if l <= 2 else float(upper_weight)) for l in layers}


def settings(pyramid: Mapping) -> list[dict]:
    """The descriptor settings cross-validation chooses from: frame sets x grids x upper-layer weights."""
    return [
        {"frames": list(f), "grid": list(g), "upper_weight": float(w)}
        for f in pyramid["frame_sets"]
        for g in pyramid["grids"]
        for w in pyramid["upper_weights"]
    ]
