"""The evaluative networks' image crop (thesis 5.3): which square of a stored view the network sees, at what size,
and the camera-frame point its grasp vectors are expressed about; `dataset.network_inputs` composes it with the grasp
vector, once, for the dataset (build_dataset, hence prediction and the simulated evaluation) and the paired trial.

A stored view is the colourised middle `render_crop` x `render_crop` of the 640 x 480 depth image at S x S
(pipeline.sim.colourise; 460 and 224 by default). Two crops (`evaluative.crop.mode`):

- `centre`: the whole stored image resized to the network's side (the thesis's middle-460 crop; the object is then
  ~20 of 64 px across and lies up to a third of the image off centre, as the cameras aim at a jittered target).
- `object`: a square of `size_m` metres at the object's depth, centred on the object's image centroid (the mask:
  every object pixel is non-zero, the background zero), so the object fills a fixed share of the input whatever the
  view's distance. An off-centre crop is the image of a camera with the same pose whose principal point moved to
  the crop's centre; its camera frame is the view's camera frame translated to the point the crop's centre sees at
  the object's median depth. The grasp vector is expressed in that frame: wrist positions minus that point,
  quaternions and joint targets unchanged (the axes are the camera's), so a grasp's position relative to the image
  centre means the same in every view.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

CROP_MODES = ("centre", "object")
#: The keys the object crop reads: evaluative.crop (mode, size_m) and the render's sim.camera (crop, depth_range).
CROP_KEYS = ("mode", "size_m", "render_crop", "depth_range")
CAMERA_COLUMNS = ("fx", "fy", "cx", "cy", "width", "height")


def crop_params(crop: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The crop's parameters (CROP_KEYS) as plain data: `evaluative.crop` with the render's `sim.camera` crop and
    depth range (workflow/rules/dag/evaluative.py); stored in the dataset's views file and the model file, so the
    trial crops as the dataset did. None (a model file from before the crop was a choice): `centre`."""
    crop = dict(crop or {"mode": "centre"})
    mode = str(crop.get("mode"))
    if mode not in CROP_MODES:
        raise ValueError(f"evaluative.crop.mode {mode!r}: one of {CROP_MODES}")
    if mode == "centre":
        return {"mode": mode}
    missing = [k for k in CROP_KEYS if k not in crop]
    if missing:
        raise ValueError(f"evaluative.crop (mode object) lacks {missing}")
    lo, hi = (float(x) for x in crop["depth_range"])
    return {"mode": mode, "size_m": float(crop["size_m"]), "render_crop": int(crop["render_crop"]),
            "depth_range": [lo, hi]}  # fmt: skip


def object_centroids(images: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(V, 2) row, column of each image's object centroid (its non-zero pixels; the image centre when there are
    none) and (V,) the object's median depth channel value (uint8 scale; -1 when empty)."""
    v, s = images.shape[:2]
    mask = images.any(axis=-1)
    n = mask.sum(axis=(1, 2))
    idx = np.arange(s, dtype=float)
    r = np.where(n > 0, (mask.sum(axis=2) * idx).sum(axis=1) / np.maximum(n, 1), (s - 1) / 2)
    c = np.where(n > 0, (mask.sum(axis=1) * idx).sum(axis=1) / np.maximum(n, 1), (s - 1) / 2)
    d0 = np.where(mask, images[..., 0].astype(float), np.nan).reshape(v, -1)
    with np.errstate(all="ignore"):
        med = np.where(n > 0, np.nanmedian(np.where(n[:, None] > 0, d0, 0.0), axis=1), -1.0)
    return np.stack([r, c], axis=1), med


def crop_boxes(images: np.ndarray, cams: Mapping[str, np.ndarray], params: Mapping[str, Any]):
    """Per view the crop (top, left, side) in stored pixels, integers, and the camera-frame point (V, 3) the crop's
    centre sees at the object's median depth (zero for `centre`: the frame is the camera's)."""
    v, s = images.shape[:2]
    if params["mode"] == "centre":
        return np.zeros(v, int), np.zeros(v, int), np.full(v, s, int), np.zeros((v, 3))
    rc, d0 = object_centroids(images)
    lo, hi = params["depth_range"]
    z = np.where(d0 >= 0, lo + (1.0 - d0 / 255.0) * (hi - lo), 0.5 * (lo + hi))  # colourise's depth channel inverted
    crop = float(params["render_crop"])
    f = np.asarray(cams["fx"], float) * s / crop  # focal length in stored pixels
    side = np.maximum(2, np.rint(params["size_m"] * f / z)).astype(int)
    top = np.rint(rc[:, 0] - (side - 1) / 2).astype(int)
    left = np.rint(rc[:, 1] - (side - 1) / 2).astype(int)
    # the rounded crop's centre back in the full depth image's pixels, then the ray at depth z (pipeline.sim.camera)
    scale = crop / s
    u = (np.asarray(cams["width"], int) - int(crop)) // 2 + (left + side / 2) * scale - 0.5
    vv = (np.asarray(cams["height"], int) - int(crop)) // 2 + (top + side / 2) * scale - 0.5
    x = (u - np.asarray(cams["cx"], float)) / np.asarray(cams["fx"], float) * z
    y = -(vv - np.asarray(cams["cy"], float)) / np.asarray(cams["fy"], float) * z
    return top, left, side, np.stack([x, y, -z], axis=1)


def crop_images(images: np.ndarray, top, left, side, size: int) -> np.ndarray:
    """uint8 (V, size, size, 3): each view's square (top, left, side), zero outside the stored image (background),
    resized as the dataset resizes (`resize_images`)."""
    import cv2

    v, s = images.shape[:2]
    out = np.empty((v, size, size, 3), np.uint8)
    for i in range(v):
        t, lf, sd = int(top[i]), int(left[i]), int(side[i])
        if t == 0 and lf == 0 and sd == s:
            out[i] = resize_images(images[i : i + 1], size)[0]
            continue
        box = np.zeros((sd, sd, 3), np.uint8)
        r0, r1, c0, c1 = max(t, 0), min(t + sd, s), max(lf, 0), min(lf + sd, s)
        if r1 > r0 and c1 > c0:
            box[r0 - t : r1 - t, c0 - lf : c1 - lf] = images[i, r0:r1, c0:c1]
        interp = cv2.INTER_AREA if sd >= size else cv2.INTER_LINEAR
        out[i] = cv2.resize(box, (size, size), interpolation=interp)
    return out


def resize_images(images: np.ndarray, size: int) -> np.ndarray:
    """uint8 (V, S, S, 3) to (V, size, size, 3): block means when S is a multiple of size (the downsampling of 5.3
    again), PIL's antialiased bilinear otherwise."""
    v, s = images.shape[:2]
    if s == size:
        return images
    if s % size == 0:
        f = s // size
        blocks = images.reshape(v, size, f, size, f, 3).astype(np.float32).mean(axis=(2, 4))
        return np.clip(np.rint(blocks), 0, 255).astype(np.uint8)
    from PIL import Image

    return np.stack([np.asarray(Image.fromarray(im).resize((size, size), Image.BILINEAR)) for im in images])


def camera_columns(views: Any) -> dict[str, np.ndarray]:
    """CAMERA_COLUMNS of a views table (DataFrame) or one view row (mapping) as (V,) arrays (those it has)."""
    return {k: np.atleast_1d(np.asarray(views[k])) for k in CAMERA_COLUMNS if k in views}


def object_extent(images: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(V,) the object's width and extent in pixels: the smaller and the larger side of the box around its mask
    (non-zero pixels); 0 where the view shows none."""
    mask = images.any(axis=-1)
    sides = []
    for axis in (2, 1):  # rows with object pixels, then columns
        hit = mask.any(axis=axis)
        idx = np.arange(hit.shape[1])
        lo = np.where(hit, idx, hit.shape[1]).min(axis=1)
        hi = np.where(hit, idx, -1).max(axis=1)
        sides.append(np.maximum(hi - lo + 1, 0))
    return np.minimum(*sides), np.maximum(*sides)
