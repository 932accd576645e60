"""EM-L's grasp-centred patch (beyond the thesis, in the spirit of Dex-Net 2.0's GQ-CNN, Mahler et al. 2017): the
square of a stored colourised view centred on the image of the grasp's contact centre, rotated so that the
approach direction's image-plane component points along the patch's +column axis, `size_m` metres across at that
point's depth, resampled to `size` x `size` pixels. `dataset.network_inputs` calls `grasp_patches` once for
build_dataset (hence training, prediction and the simulated evaluation) and the paired trial.

The contact centre: the candidates store no contact point, and the wrist target (the hand's root) lies ~0.33 m
behind the palm, so the centre is the grasp frame's origin (the palm surface centre, `pipeline.sim.hand.
palm_offset`) at the last waypoint, and the approach is that frame's z axis (the palm normal, the direction the
scripted and GM grasps close along). Both come from the grasp vector's camera-frame wrist pose, so the patch is a
function of what the network is given.

Pixels (pipeline.sim.camera): a camera-frame point (x, y, z) (looking along -z, y up) is at u = cx + fx x / -z,
v = cy - fy y / -z of the full depth image; the stored view is its middle `render_crop` square at S x S.
"""

from __future__ import annotations

from collections.abc import Mapping
from functools import lru_cache
from typing import Any

import numpy as np

from pipeline.core import transforms as T
from pipeline.sim import candidates as K
from pipeline.sim import hand as H

#: evaluative.patch's keys with the render's camera crop (workflow/rules/dag/evaluative.py adds it)
PATCH_KEYS = ("size_m", "size", "render_crop")
MIN_DEPTH = 0.05  # m: a centre closer than this (or behind the camera) gets an empty patch


def patch_params(patch: Mapping[str, Any] | None) -> dict[str, Any] | None:
    """The patch's parameters as plain data (stored in the dataset's views file and EM-L's model file), None for
    none (EM1 / EM2 files). A missing key raises, naming it."""
    if patch is None:
        return None
    missing = [k for k in PATCH_KEYS if k not in patch]
    if missing:
        raise ValueError(f"evaluative.patch lacks {missing}")
    size_m, size, crop = float(patch["size_m"]), int(patch["size"]), int(patch["render_crop"])
    if not size_m > 0 or size < 8 or crop < 1:
        raise ValueError(f"evaluative.patch: size_m > 0, size >= 8 needed, got {size_m}, {size}")
    return {"size_m": size_m, "size": size, "render_crop": crop}


@lru_cache(maxsize=1)
def grasp_frame_offset() -> tuple[np.ndarray, np.ndarray]:
    """(palm centre in the wrist frame (3,), grasp frame axes in the wrist frame (3, 3)); one hand model build."""
    c, r = H.palm_offset()
    return np.asarray(c, float), np.asarray(r, float)


def contact_centres(wrist_pos: np.ndarray, wrist_quat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(N, 3) grasp frame origins and (N, 3) approach directions (its z axis) of wrist poses (N, 3), (N, 4 wxyz),
    in the frame the poses are given in."""
    c, r = grasp_frame_offset()
    q = T.normalise(np.asarray(wrist_quat, float))
    centre = np.asarray(wrist_pos, float) + T.quat_rotate(q, np.broadcast_to(c, q.shape[:-1] + (3,)))
    return centre, T.quat_rotate(q, np.broadcast_to(r[:, 2], q.shape[:-1] + (3,)))


def stored_pixels(points: np.ndarray, cams: Mapping[str, np.ndarray], s: int, crop: int) -> np.ndarray:
    """(N, 2) column, row (pixel-centre coordinates) of camera-frame points (N, 3) in the stored S x S view; `cams`
    per point (N,) arrays. Points at z >= 0 give NaN."""
    p = np.asarray(points, float)
    depth = np.where(p[:, 2] < 0, -p[:, 2], np.nan)
    u = cams["cx"] + cams["fx"] * p[:, 0] / depth
    v = cams["cy"] - cams["fy"] * p[:, 1] / depth
    scale = crop / s
    col = (u + 0.5 - (np.asarray(cams["width"], int) - crop) // 2) / scale - 0.5
    row = (v + 0.5 - (np.asarray(cams["height"], int) - crop) // 2) / scale - 0.5
    return np.stack([col, row], axis=1)


def grasp_patches(
    images: np.ndarray,
    cams: Mapping[str, np.ndarray],
    view_index: np.ndarray,
    centre: np.ndarray,
    approach: np.ndarray,
    params: Mapping[str, Any],
) -> np.ndarray:
    """uint8 (N, P, P, 3): grasp i's patch of stored view `view_index[i]` (images (V, S, S, 3), `cams` (V,) camera
    columns), centred on camera-frame point centre[i], the image of approach[i] along +column, `size_m` across at
    the centre's depth; zero outside the view (background) and for a centre behind the camera."""
    import cv2

    vi = np.asarray(view_index, np.int64)
    n, s, p = len(vi), images.shape[1], int(params["size"])
    out = np.zeros((n, p, p, 3), np.uint8)
    if not n:
        return out
    crop = int(params["render_crop"])
    cam = {k: np.asarray(cams[k], float)[vi] for k in ("fx", "fy", "cx", "cy", "width", "height")}
    centre, approach = np.asarray(centre, float), np.asarray(approach, float)
    depth = -centre[:, 2]
    ok = depth >= MIN_DEPTH
    c = stored_pixels(np.where(ok[:, None], centre, [0, 0, -1.0]), cam, s, crop)
    ahead = stored_pixels(np.where(ok[:, None], centre + 1e-3 * approach, [0, 0, -1.0]), cam, s, crop)
    d = ahead - c
    d = np.where((np.linalg.norm(d, axis=1) > 1e-9)[:, None] & np.isfinite(d), d, [1.0, 0.0])  # along the axis
    theta = np.arctan2(d[:, 1], d[:, 0])
    side = cam["fx"] * s / crop * params["size_m"] / np.where(ok, depth, 1.0)  # stored pixels across
    k = p / side
    cos, sin = k * np.cos(theta), k * np.sin(theta)
    # dest = k Rot(-theta) (src - c) + (p - 1) / 2: the approach's image direction goes to +column
    m = np.stack([np.stack([cos, sin], 1), np.stack([-sin, cos], 1)], 1)  # (N, 2, 2)
    t = (p - 1) / 2 - np.einsum("nij,nj->ni", m, c)
    affine = np.concatenate([m, t[:, :, None]], axis=2)
    for i in np.flatnonzero(ok & np.isfinite(c).all(1)):
        out[i] = cv2.warpAffine(images[vi[i]], affine[i], (p, p), flags=cv2.INTER_LINEAR, borderValue=0)
    return out


def vector_patches(images, cams, view_index, vec: np.ndarray, params: Mapping[str, Any]) -> np.ndarray:
    """`grasp_patches` of grasp vectors (N, 280; thesis order, camera frame, before any crop origin): centred on
    the grasp frame of the last waypoint (the grip)."""
    last = np.asarray(vec, float)[:, (K.NWAYPOINTS - 1) * H.NWAYPOINT : K.NWAYPOINTS * H.NWAYPOINT]
    centre, approach = contact_centres(last[:, 0:3], last[:, 3:7])
    return grasp_patches(images, cams, view_index, centre, approach, params)


def decode_patches(column: Any) -> np.ndarray | None:
    """uint8 (N, P, P, 3) from the dataset's `patch` column (bytes per row); None when any row has none."""
    if not len(column) or column.isna().any():
        return None
    p = int(round(np.sqrt(len(column.iloc[0]) / 3)))
    return np.frombuffer(b"".join(column), np.uint8).reshape(len(column), p, p, 3).copy()


def patch_extent(patches: np.ndarray) -> np.ndarray:
    """(N,) the share of each patch's pixels that show the object (non-zero), for the docs' measurements."""
    return np.asarray(patches).any(axis=-1).mean(axis=(1, 2))
