"""Bounding boxes of image masks: the window a computation over a few pixels of an image is confined to (the depth
sensor's object window, the noise model's work window, the colourised image's curvature window)."""

from __future__ import annotations

import numpy as np


def mask_bbox(mask: np.ndarray, pad: int = 1) -> tuple[slice, slice]:
    """The rows and columns of a mask's bounding box, grown by `pad` (clamped to the image)."""
    rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    h, w = mask.shape
    return (
        slice(max(int(rows[0]) - pad, 0), min(int(rows[-1]) + pad + 1, h)),
        slice(max(int(cols[0]) - pad, 0), min(int(cols[-1]) + pad + 1, w)),
    )
