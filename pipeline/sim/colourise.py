"""The colourised image of thesis Section 5.3 (Figure 5.4): the evaluative networks' view of an object.

A depth image's middle 460 x 460 crop, downsampled to 224 x 224 (holes and background left out of the averaging),
with the mean and Gaussian curvature of the object's surface on that image (`curvatures`: finite differences of
the smoothed depth surface) as the second and third channels (`colourise`).  The sensor's noisy depth comes from
`pipeline.sim.camera` (`full_view` makes the image of one view).
"""

from __future__ import annotations

import math

import numpy as np

from pipeline.core.masks import mask_bbox


def curvatures(depth: np.ndarray, f: float, smooth_px: float = 2.0) -> tuple[np.ndarray, np.ndarray]:
    """Mean and Gaussian curvature (1/m, 1/m^2) of the depth surface z(x, y), x = u z / f, by finite differences
    of a Gaussian-smoothed depth map (holes filled from their neighbourhood first)."""
    import cv2

    valid = depth > 0
    z = depth.astype(np.float32).copy()
    if valid.any() and not valid.all():
        z[~valid] = np.float32(np.median(depth[valid]))
    if smooth_px > 0:
        z = cv2.GaussianBlur(z, (0, 0), smooth_px)
    z = z.astype(float)
    scale = f / np.maximum(z, 1e-6)  # pixels per metre at that depth
    zv, zu = np.gradient(z)
    zx, zy = zu * scale, zv * scale
    zuu = np.gradient(zu, axis=1)
    zvv = np.gradient(zv, axis=0)
    zuv = np.gradient(zu, axis=0)
    zxx, zyy, zxy = zuu * scale**2, zvv * scale**2, zuv * scale**2
    g = 1 + zx**2 + zy**2
    k_gauss = (zxx * zyy - zxy**2) / g**2
    k_mean = ((1 + zx**2) * zyy - 2 * zx * zy * zxy + (1 + zy**2) * zxx) / (2 * g**1.5)
    return k_mean, k_gauss


def colourise(
    depth: np.ndarray,
    mask: np.ndarray | None,
    f: float,
    size: int = 224,
    crop: int = 460,
    depth_range: tuple[float, float] = (0.3, 1.2),
    mean_scale: float = 30.0,
    gauss_scale: float = 900.0,
    smooth_px: float = 1.0,
) -> np.ndarray:
    """Section 5.3's 3-channel image: crop the middle `crop` x `crop` of the depth image and downsample it to
    `size` x `size` (holes and background excluded from the averaging), then add mean and Gaussian curvature of
    the object's surface computed on that image.  Channels mapped to uint8: depth (near = bright, over
    `depth_range`), 0.5 + 0.5 tanh(H / mean_scale), 0.5 + 0.5 tanh(K / gauss_scale).  Outside `mask` (the
    object) every channel is 0."""
    import cv2

    h, w = depth.shape
    top, left = (h - crop) // 2, (w - crop) // 2
    d = depth[top : top + crop, left : left + crop]
    keep = d > 0 if mask is None else mask[top : top + crop, left : left + crop] & (d > 0)
    dk = np.empty((crop, crop, 2), np.float32)  # depth and coverage, resized together
    dk[..., 0] = np.where(keep, d, 0)
    dk[..., 1] = keep
    small = cv2.resize(dk, (size, size), interpolation=cv2.INTER_AREA)
    inside = small[..., 1] > 0.5
    img = np.zeros((size, size, 3), np.uint8)
    if not inside.any():
        return img
    # Curvature where it is kept: the object's bounding box with a margin wider than the smoothing kernel and the
    # two finite differences (outside the object the map is the constant hole fill, so this equals the whole image).
    win = mask_bbox(inside, pad=int(math.ceil(4 * smooth_px)) + 6)
    z = np.where(inside[win], small[win][..., 0] / np.maximum(small[win][..., 1], 1e-6), 0.0)
    h_mean, k_gauss = curvatures(z, f * size / crop, smooth_px)
    ins = inside[win]
    zi = z[ins]
    c0 = 1 - np.clip((zi - depth_range[0]) / (depth_range[1] - depth_range[0]), 0, 1)
    c1 = 0.5 + 0.5 * np.tanh(h_mean[ins] / mean_scale)
    c2 = 0.5 + 0.5 * np.tanh(k_gauss[ins] / gauss_scale)
    block = img[win]
    block[ins] = np.clip(np.round(np.stack([c0, c1, c2], -1) * 255), 0, 255).astype(np.uint8)
    return img
