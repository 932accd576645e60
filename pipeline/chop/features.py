"""Layer-1 feature extraction for CHOP (thesis Section 3.3.1, Figures 3.4 and 3.5).

theta polarised filter pairs, 180/theta degrees apart: each pair is an oriented derivative-of-Gaussian filter and
its inverse. Superposing the rectified outputs of a pair, max(r, 0) + max(-r, 0) = |r|, makes the response invariant
to which side of the edge is brighter ("it is the absolute value of the difference that matters"). Then the
strongest orientation per pixel, non-maxima suppression over a Euclidean (disk) neighbourhood, and a threshold T
(a fraction of the image's strongest response) give the suppressed feature set F-hat: one layer-1 realisation
per surviving (image, pixel), labelled by its orientation bin (part 0..theta-1).
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import asdict, is_dataclass
from typing import Any

import cv2
import numpy as np
import pandas as pd
from scipy import ndimage

_BATCH = 500  # images per cv2.filter2D call (channels <= 512)
LAYER1_KEYS = ("theta", "filter_size", "filter_sigma", "nms_radius", "threshold")  # the arguments of `extract`


def filter_bank(theta: int = 6, size: int = 7, sigma: float = 1.0) -> np.ndarray:
    """The theta "original" filters of Figure 3.4 (their pairs are the negations): first derivative of a
    Gaussian across direction part * 180/theta degrees (x right, y down), zero mean, unit L1 norm."""
    half = size // 2
    yy, xx = np.mgrid[-half : half + 1, -half : half + 1].astype(np.float64)
    out = np.empty((theta, size, size))
    for i in range(theta):  # theta filters, not a hot path
        a = np.pi * i / theta
        u = xx * np.cos(a) + yy * np.sin(a)  # coordinate across the edge
        v = -xx * np.sin(a) + yy * np.cos(a)  # along the edge
        g = -u * np.exp(-(u**2) / (2 * sigma**2) - (v**2) / (2 * (1.5 * sigma) ** 2))
        g -= g.mean()
        out[i] = g / np.abs(g).sum()
    return out


def gabor_filters(theta: int = 6, size: int = 11, sigma: float = 1.6, wavelength: float = 6.0) -> np.ndarray:
    """Visualisation filters of Figure 3.5: one even Gabor per orientation, a bright line along the edge
    direction of the matching extraction filter (the gradient is at part * 180/theta degrees)."""
    ks = []
    for i in range(theta):
        k = cv2.getGaborKernel((size, size), sigma, np.pi * i / theta, wavelength, 0.6, 0.0, ktype=cv2.CV_64F)
        ks.append(np.clip(k, 0, None) / k.max())
    return np.stack(ks)


def responses(images: np.ndarray, theta: int = 6, filter_size: int = 7, filter_sigma: float = 1.0) -> np.ndarray:
    """|f_i * s_n| for all images and orientations: float32 (N, theta, H, W). Images as (N, H, W) uint8."""
    imgs = np.asarray(images, dtype=np.float32) / 255.0
    n, h, w = imgs.shape
    bank = filter_bank(theta, filter_size, filter_sigma).astype(np.float32)
    out = np.empty((n, theta, h, w), np.float32)
    for b in range(0, n, _BATCH):  # batches of images as channels of one cv2 call
        stack = np.ascontiguousarray(imgs[b : b + _BATCH].transpose(1, 2, 0))
        for i in range(theta):
            # correlation with the flipped kernel = convolution; zero border: outside the image is background
            r = cv2.filter2D(stack, cv2.CV_32F, bank[i][::-1, ::-1], borderType=cv2.BORDER_CONSTANT)
            r = r.reshape(h, w, -1)
            out[b : b + _BATCH, i] = np.abs(r).transpose(2, 0, 1)
    return out


def _jitter(h: int, w: int) -> np.ndarray:
    """A fixed pseudo-random pattern in [0, 1e-6) that only breaks exact ties, so a flat ridge yields peaks
    spaced about the suppression radius apart (a monotone ramp would leave only the ridge's end)."""
    return np.random.default_rng(12345).random((h, w)) * 1e-6


def disk(radius: float) -> np.ndarray:
    r = int(np.floor(radius))
    yy, xx = np.mgrid[-r : r + 1, -r : r + 1]
    return (xx**2 + yy**2) <= radius**2 + 1e-9


def extract(
    images: np.ndarray,
    image_ids: np.ndarray | None = None,
    *,
    theta: int = 6,
    filter_size: int = 7,
    filter_sigma: float = 1.0,
    nms_radius: float = 1.0,
    threshold: float = 0.15,
) -> pd.DataFrame:
    """Suppressed layer-1 features F-hat (Section 3.3.1) of (N, H, W) uint8 images.

    Returns one row per realisation: image (id), x, y (int32 pixel), part (orientation bin), response.
    A pixel keeps its strongest orientation; it survives if it is the maximum of its disk of radius
    `nms_radius` (exact ties broken by a fixed tiny pseudo-random pattern, so a flat ridge gives spaced peaks) and
    its response exceeds T = threshold * (the image's maximum response). A blank image yields no rows.
    """
    images = np.asarray(images)
    if images.ndim != 3:
        raise ValueError(f"images must be (N, H, W), got shape {images.shape}")
    n, h, w = images.shape
    ids = np.arange(n, dtype=np.int64) if image_ids is None else np.asarray(image_ids, dtype=np.int64)
    cols = {"image": [], "x": [], "y": [], "part": [], "response": []}
    for b in range(0, n, _BATCH):
        r = responses(images[b : b + _BATCH], theta, filter_size, filter_sigma)
        best = r.max(axis=1)
        part = r.argmax(axis=1)
        score = best.astype(np.float64) + _jitter(h, w) * best.max(axis=(1, 2), keepdims=True)
        peak = ndimage.maximum_filter(score, footprint=disk(nms_radius)[None], mode="constant", cval=0.0)
        t = threshold * best.max(axis=(1, 2), keepdims=True)
        keep = (score >= peak) & (best > t) & (best > 1e-6)
        k, yy, xx = np.nonzero(keep)
        cols["image"].append(ids[b + k])
        cols["x"].append(xx.astype(np.int32))
        cols["y"].append(yy.astype(np.int32))
        cols["part"].append(part[k, yy, xx].astype(np.int32))
        cols["response"].append(best[k, yy, xx].astype(np.float32))
    if n == 0:
        return pd.DataFrame(
            {c: np.array([], dt) for c, dt in zip(cols, [np.int64, np.int32, np.int32, np.int32, np.float32])}
        )
    return pd.DataFrame({c: np.concatenate(v) for c, v in cols.items()})


def _params_dict(params: Any) -> dict[str, Any]:
    """Learning parameters as a dict: a dataclass (`pipeline.chop.layers.Params`), a JSON string or a mapping."""
    if isinstance(params, Mapping):
        return dict(params)
    if isinstance(params, str):
        return json.loads(params)
    if is_dataclass(params):
        return asdict(params)
    return dict(vars(params))


def layer1_kwargs(params: Any) -> dict[str, Any]:
    """The feature-extraction arguments learning used (Section 3.3.1), so test images get the same layer 1."""
    p = _params_dict(params)
    return {k: p[k] for k in LAYER1_KEYS if k in p}


def extract_with(images: np.ndarray, ids: Sequence[int], params: Any) -> pd.DataFrame:
    """`extract` with the layer-1 arguments of a vocabulary's learning parameters (`layer1_kwargs`)."""
    return extract(np.asarray(images, dtype=np.uint8), np.asarray(ids, dtype=np.int64), **layer1_kwargs(params))
