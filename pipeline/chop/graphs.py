"""Image graphs of CHOP (thesis Section 3.1, Eq. 3.1).

Every realisation is the centre of a receptive field of radius rad; a directed edge e_jk goes from the centre R_j
to each other realisation R_k of the same image within distance rad (Eq. 3.1). Receptive fields are symmetric,
so both directions exist. All images are built in ONE k-d tree query: each image is shifted along x by a
stride larger than any image plus 2 rad, so fields never reach across images.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree


def build_edges(image: np.ndarray, x: np.ndarray, y: np.ndarray, rad: float) -> tuple[np.ndarray, np.ndarray]:
    """Directed star edges (src = centre, dst = peripheral) of the data graph, Eq. 3.1: every ordered pair of
    distinct realisations of one image with Euclidean distance <= rad. Sorted by (src, dst)."""
    image = np.asarray(image)
    x = np.asarray(x, np.float64)
    y = np.asarray(y, np.float64)
    if len(x) < 2:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    _, img_idx = np.unique(image, return_inverse=True)
    stride = (x.max() - x.min()) + 4 * rad + 10
    pts = np.column_stack([x - x.min() + img_idx * stride, y])
    pairs = cKDTree(pts).query_pairs(r=rad + 1e-9, output_type="ndarray")
    if len(pairs) == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    src = np.concatenate([pairs[:, 0], pairs[:, 1]]).astype(np.int64)
    dst = np.concatenate([pairs[:, 1], pairs[:, 0]]).astype(np.int64)
    order = np.lexsort((dst, src))
    return src[order], dst[order]
