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

Per-part shape subspaces (after [158]'s "four distance functions to embed object parts in shape subspaces having
different invariance features"): each realisation of a part of layer >= 2 has a leaf configuration, the positions
of its layer-1 leaves in the part's node order (the children's leaves, concatenated). `fit_shape_model` gives each
part its full Procrustes mean shape (Kendall pre-shape space, complex notation, Dryden & Mardia ch. 3-4), and
`shape_distances` each realisation's distance to it in four spaces with different invariance:

- `euclidean`: centred configuration to the mean (mean size times mean pre-shape): translation only;
- `preshape`: pre-shape (centred, unit centroid size) to the mean pre-shape: translation + scale;
- `partial`: partial Procrustes, min over rotations of the centred configuration to the sized mean: translation +
  rotation (size-and-shape; Dryden & Mardia's partial Procrustes distance compares pre-shapes, which would make it
  scale-invariant like `full`);
- `full`: full Procrustes, sqrt(1 - |<mu, w>|^2) on pre-shapes: translation + scale + rotation (similarity).

A distance kind enters the descriptor as a pseudo-frame of the same name: the parts' raw-frame pyramid with soft
counts exp(-d^2 / s^2) (s^2 the part's mean d^2 over the realisations the model was fitted on) instead of 0/1,
so a realisation close to its part's mean shape counts more. Like the frames, a kind enters only when
cross-validation inside the training split picks a frame set holding it.

`bag_of_parts` is the plain bag the pyramid refines: per layer, one histogram of part indices per image (optionally
per cell of an image grid), divided by the image's count of realisations, then log(1 + that count); no frames and
no per-block normalisation (the descriptor ablation of benchmarks/bench_chop_descriptor.py compares the two).

What this is not: [158] puts a loss inside inference and learns its embedding; here the frames are fixed
normalisations of the whole image's layer-1 configuration and the shape distances re-weight counts after inference.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
import scipy.sparse as sp

FRAMES = ("raw", "translation", "scale", "rotation")
SHAPE_KINDS = ("euclidean", "preshape", "partial", "full")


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


# ----------------------------------------------------------------------------------------------
# Per-part shape spaces: leaf configurations, Procrustes means, four distances
# ----------------------------------------------------------------------------------------------
def _ragged_take(off: np.ndarray, flat: np.ndarray, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rows `idx` of a ragged array (offsets `off`, values `flat`), concatenated: (new offsets, new values)."""
    lens = off[idx + 1] - off[idx]
    new_off = np.r_[0, np.cumsum(lens)].astype(np.int64)
    return new_off, flat[np.repeat(off[idx] - new_off[:-1], lens) + np.arange(new_off[-1])]


def leaf_configurations(realisations: pd.DataFrame) -> dict[tuple[int, int, int], tuple[np.ndarray, np.ndarray]]:
    """Per (layer, part, m) of layers >= 2: (rows of `realisations`, complex (n, m) leaf positions x + iy).

    A realisation's leaves are its children's leaves concatenated in the part's node order (layer 2: its
    layer-1 children themselves), found through `rid` / `children` (per-layer realisation ids). Parts whose
    realisations differ in leaf count are split by m; a realisation with a child id missing from the table is
    left out.
    """
    lay = realisations.layer.to_numpy()
    rid = realisations.rid.to_numpy().astype(np.int64)
    pos = realisations.x_img.to_numpy(np.float64) + 1j * realisations.y_img.to_numpy(np.float64)
    part = realisations.part.to_numpy().astype(np.int64)
    children = realisations.children.to_numpy()
    out: dict[tuple[int, int, int], tuple[np.ndarray, np.ndarray]] = {}
    prev = None  # the layer below, in rid order: (rids, leaf offsets, leaf rows of `realisations`)
    for layer in np.unique(lay):
        rows = np.flatnonzero(lay == layer)
        rows = rows[np.argsort(rid[rows], kind="stable")]
        if prev is None:  # the lowest layer present: each realisation is its own leaf
            prev = (rid[rows], np.arange(len(rows) + 1), rows)
            continue
        p_rid, p_off, p_leaf = prev
        n_ch = np.fromiter((len(c) for c in children[rows]), np.int64, len(rows))
        flat = np.concatenate([np.asarray(c, np.int64) for c in children[rows]]) if n_ch.sum() else np.zeros(0, int)
        parent = np.repeat(np.arange(len(rows)), n_ch)
        at = np.clip(np.searchsorted(p_rid, flat), 0, max(len(p_rid) - 1, 0))
        ok = (p_rid[at] == flat) if len(p_rid) else np.zeros(len(flat), bool)
        good = np.ones(len(rows), bool)
        good[parent[~ok]] = False
        rows, n_ch = rows[good], n_ch[good]
        at = at[good[parent]]
        c_off, leaf = _ragged_take(p_off, p_leaf, at)  # children's leaves, children in order, parents in order
        off = c_off[np.r_[0, np.cumsum(n_ch)]]
        n_leaf = np.diff(off)
        for pt, m in set(zip(part[rows].tolist(), n_leaf.tolist())):
            sel = np.flatnonzero((part[rows] == pt) & (n_leaf == m))
            if m > 0:
                out[(int(layer), int(pt), int(m))] = (rows[sel], pos[leaf[off[sel][:, None] + np.arange(m)]])
        prev = (rid[rows], off, leaf)
    return out


def _preshape(z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(centred configurations, centroid sizes, pre-shapes) of complex (n, m) configurations."""
    zc = z - z.mean(axis=1, keepdims=True)
    size = np.sqrt(np.sum(np.abs(zc) ** 2, axis=1))
    return zc, size, zc / np.where(size > 1e-12, size, np.inf)[:, None]


def procrustes_mean(z: np.ndarray) -> tuple[np.ndarray, float]:
    """Full Procrustes mean pre-shape (unit complex m-vector) and mean centroid size of configurations (n, m).

    The mean is the leading eigenvector of sum_i w_i w_i^* over the pre-shapes w_i (Kent 1994; Dryden & Mardia
    Result 3.2); its free rotation is fixed to face the plain average of the pre-shapes, so that the distances
    without rotation invariance (euclidean, preshape) are measured to a mean in the data's own orientation.
    """
    _, size, w = _preshape(np.asarray(z, np.complex128))
    _, vec = np.linalg.eigh(w.T @ w.conj())  # sum_i w_i w_i^* (rows of w are the w_i)
    mu = vec[:, -1]
    phase = np.vdot(mu, w.mean(axis=0))
    if abs(phase) > 1e-12:
        mu = mu * phase / abs(phase)
    return mu, float(size.mean())


def shape_distances(z: np.ndarray, mu: np.ndarray, size: float) -> np.ndarray:
    """(n, 4) distances of configurations z (n, m) to the mean (pre-shape mu, centroid size `size`), columns in
    SHAPE_KINDS order: euclidean (translation-invariant), preshape (+ scale), partial Procrustes (translation +
    rotation), full Procrustes (similarity). All are 0 for z = size * mu up to the transformations each ignores."""
    zc, s, w = _preshape(np.asarray(z, np.complex128))
    mean = size * mu
    euclid = np.sqrt(np.sum(np.abs(zc - mean) ** 2, axis=1))
    pre = np.sqrt(np.sum(np.abs(w - mu) ** 2, axis=1))
    inner = np.abs(zc @ mu.conj())  # |<mu, zc>|: the best rotation aligns the two
    partial = np.sqrt(np.maximum(s**2 + size**2 - 2 * size * inner, 0.0))
    full = np.sqrt(np.maximum(1.0 - np.abs(w @ mu.conj()) ** 2, 0.0))
    return np.stack([euclid, pre, partial, full], axis=1)


@dataclass
class ShapeModel:
    """Per (layer, part, m): mean pre-shape, mean centroid size and per-kind mean squared distance (s^2)."""

    means: dict[tuple[int, int, int], tuple[np.ndarray, float, np.ndarray]] = field(default_factory=dict)


def fit_shape_model(realisations: pd.DataFrame) -> ShapeModel:
    """Each part's Procrustes mean shape and distance scales from these realisations (e.g. the training split's:
    no labels are used, but no test image should shape the model)."""
    model = ShapeModel()
    for key, (_, z) in leaf_configurations(realisations).items():
        mu, size = procrustes_mean(z)
        model.means[key] = (mu, size, np.mean(shape_distances(z, mu, size) ** 2, axis=0))
    return model


def soft_counts(realisations: pd.DataFrame, model: ShapeModel, kinds: Sequence[str] = SHAPE_KINDS) -> np.ndarray:
    """(len(realisations), len(kinds)) weights exp(-d^2 / s^2) of each realisation in each shape space; 1 where
    no distance is defined (layer 1, parts the model has not seen, a part whose fitted s^2 is 0)."""
    col = [SHAPE_KINDS.index(k) for k in kinds]
    out = np.ones((len(realisations), len(kinds)))
    for key, (rows, z) in leaf_configurations(realisations).items():
        if key in model.means:
            mu, size, s2 = model.means[key]
            d2 = shape_distances(z, mu, size)[:, col] ** 2
            s2 = s2[col]
            out[rows] = np.where(s2 > 1e-12, np.exp(-d2 / np.where(s2 > 1e-12, s2, 1.0)), 1.0)
    return out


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


def pyramid_blocks(
    realisations: pd.DataFrame,
    image_ids: Sequence[int],
    parts_per_layer: Mapping[int, int],
    image_size: tuple[int, int],
    frames: Sequence[str] = FRAMES,
    grids: Sequence[int] = (1, 2, 4, 7),
    rotation_layers: Sequence[int] = (1,),
    box: float = 2.0,
    shape_model: ShapeModel | None = None,
    shape_frame: str = "raw",
) -> PyramidBlocks:
    """Every (frame, layer, g) block of `image_ids` from inference realisations (layer, image, x_img, y_img, part).

    The frame of an image is that of its layer-1 realisations (`image_frames`); layer-1 parts are theta =
    parts_per_layer[1] orientation bins over pi, turned with the rotation frame (soft, two bins). A shape kind
    among `frames` (SHAPE_KINDS; the realisations then need `rid` and `children`) gives the layers >= 2 in raw
    positions with soft counts from `shape_model` (`soft_counts`; fitted on these realisations when None).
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
    kinds = [f for f in frames if f in SHAPE_KINDS]
    soft = None
    if kinds:
        model = shape_model if shape_model is not None else fit_shape_model(realisations)
        soft = soft_counts(realisations, model, kinds)[found]
    out = PyramidBlocks(image_ids)
    pending = []
    for frame in frames:
        for layer, n_parts in sorted(parts_per_layer.items()):
            if (frame == "rotation" and layer not in rotation_layers) or (frame in kinds and layer < 2):
                continue
            sel = lay_all == layer
            row, part = row_all[sel], part_all[sel]
            if frame in kinds:  # soft counts, positions in `shape_frame`
                weight = soft[sel, kinds.index(frame)]
                u, v = frame_coordinates(shape_frame, x_all[sel], y_all[sel], row, fr, image_size, box)
            else:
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
                pending.append(((frame, int(layer), int(g)), row, (cy * g + cx) * n_parts + part, weight,
                                g * g * int(n_parts), int(n_parts)))  # fmt: skip
    for key, r, c, val, width in _normalised_blocks(pending):
        out.blocks[key] = (r, c, val, width)
    return out


def _normalised_blocks(pending):
    """Per block (key, row, col, val, width, n_parts): counts summed per (row, col), square-rooted, L2-normalised
    per (row, cell of `n_parts` columns); [(key, row, col, value, width)].  All blocks at once, side by side: one
    np.unique and two bincounts (one image at a time, the overhead of ~65 small calls dominated).  Entries keep
    their order within a block, so the values are those of block-by-block sums, bit for bit."""
    if not pending:
        return []
    widths = np.array([p[4] for p in pending], np.int64)
    n_parts = np.array([p[5] for p in pending], np.int64)
    col_off = np.concatenate([[0], np.cumsum(widths)[:-1]])
    cells = widths // n_parts
    cell_off = np.concatenate([[0], np.cumsum(cells)[:-1]])
    n_cols, n_cells = int(widths.sum()), int(cells.sum())
    counts = [len(p[1]) for p in pending]
    which = np.repeat(np.arange(len(pending)), counts)
    row = np.concatenate([p[1] for p in pending]).astype(np.int64)
    col = np.concatenate([p[2] for p in pending]).astype(np.int64) + col_off[which]
    val = np.concatenate([p[3] for p in pending]).astype(np.float64)
    uniq, inv = np.unique(row * n_cols + col, return_inverse=True)
    v = np.sqrt(np.bincount(inv, val, len(uniq)))
    r, cg = uniq // n_cols, uniq % n_cols
    b = np.searchsorted(col_off, cg, side="right") - 1
    c = cg - col_off[b]
    cell = r * n_cells + cell_off[b] + c // n_parts[b]
    norm = np.sqrt(np.bincount(cell, v * v))
    v = v / np.maximum(norm[cell], 1e-12)
    order = np.argsort(b, kind="stable")  # per block, in (row, column) order as np.unique left them
    bounds = np.searchsorted(b[order], np.arange(len(pending) + 1))
    out = []
    for i, p in enumerate(pending):
        sl = order[bounds[i] : bounds[i + 1]]
        out.append((p[0], r[sl], c[sl], v[sl], int(p[4])))
    return out


def config_blocks(
    realisations: pd.DataFrame,
    image_ids: Sequence[int],
    train_ids: Sequence[int],
    parts_per_layer: Mapping[int, int],
    image_size: tuple[int, int],
    pyramid: Mapping,
) -> tuple[PyramidBlocks, list[str], list[int]]:
    """(blocks, frames, grid levels) for every setting of the `chop_eval.classify.pyramid` config section: the
    union of its frame sets and grids; a shape kind among them gets its parts' mean shapes from the realisations
    of `train_ids` alone (no labels are used, but no test image should shape the model)."""
    grids = sorted({int(g) for grid in pyramid["grids"] for g in grid})
    order = FRAMES + SHAPE_KINDS
    frames = sorted({f for fs in pyramid["frame_sets"] for f in fs}, key=order.index)
    model = None
    if set(frames) & set(SHAPE_KINDS):
        model = fit_shape_model(realisations[realisations.image.isin(np.asarray(train_ids))])
    blocks = pyramid_blocks(
        realisations, image_ids, parts_per_layer, image_size, frames, grids, pyramid["rotation_layers"],
        pyramid["box"], model,
    )  # fmt: skip
    return blocks, frames, grids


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


# ----------------------------------------------------------------------------------------------
# The plain bag of parts
# ----------------------------------------------------------------------------------------------
def bag_of_parts(
    realisations: pd.DataFrame,
    image_ids: Sequence[int],
    parts_per_layer: Mapping[int, int],
    grid: Sequence[int] = (1,),
    image_size: tuple[int, int] | None = None,
) -> np.ndarray:
    """Per layer, each image's histogram of part indices, then its log(1 + count) of realisations.

    `grid` adds a spatial pyramid: for g in `grid`, the image (`image_size` = (height, width), positions from the
    realisations' `x_img`, `y_img`) is cut into g x g cells and each cell gets its own histogram; g = 1 is the
    plain bag. Every histogram is divided by the image's number of realisations at that layer.
    Rows follow `image_ids`; columns: per layer, per g, g*g*n_parts bins, then one count.
    An image with nothing at a layer gets zeros there (Section 3.5's "bag of parts" representation).
    """
    image_ids = np.asarray(image_ids, dtype=np.int64)
    row_of = pd.Series(np.arange(len(image_ids)), index=image_ids)
    if any(g > 1 for g in grid) and image_size is None:
        raise ValueError("a spatial grid needs image_size")
    blocks = []
    for layer, n_parts in parts_per_layer.items():
        r = realisations[(realisations.layer == layer) & realisations.image.isin(image_ids)]
        rows = row_of[r.image.to_numpy()].to_numpy()
        total = np.bincount(rows, minlength=len(image_ids)).astype(float)
        for g in grid:
            cell = np.zeros(len(r), np.int64)
            if g > 1:
                h, w = image_size
                cx = np.clip((r.x_img.to_numpy() * g / w).astype(np.int64), 0, g - 1)
                cy = np.clip((r.y_img.to_numpy() * g / h).astype(np.int64), 0, g - 1)
                cell = cy * g + cx
            hist = np.zeros((len(image_ids), g * g * n_parts))
            np.add.at(hist, (rows, cell * n_parts + r.part.to_numpy()), 1.0)
            blocks.append(hist / np.maximum(total, 1.0)[:, None])
        blocks.append(np.log1p(total)[:, None])
    return np.concatenate(blocks, axis=1) if blocks else np.zeros((len(image_ids), 0))
