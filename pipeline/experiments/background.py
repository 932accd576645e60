"""How much of a learned CHOP vocabulary describes background texture (thesis Section 3.5.1, Table 3.3's M-RBI).

The thesis credits CHOP's M-RBI margin to the MDL criterion and the per-layer part limit "removing infrequent,
spurious patterns from background images". This measures it on a vocabulary learned from images whose foreground
is known (the generated M-RBI digits' mattes, `pipeline.shapes.datasets.mnist_rbi_with_mattes`):

- a layer-1 realisation is *background* when its pixel lies outside the foreground mask (the matte above `level`,
  dilated by `margin` pixels: an edge feature sits on the stroke's boundary, within the filter's half-width);
- a realisation of a higher layer is background when most of its receptive field (its support: the layer-1
  realisations under it) is background;
- a part is background when most of its realisations are.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd
from scipy import ndimage, sparse


def foreground_masks(mattes: np.ndarray, level: float = 0.5, margin: int = 2) -> np.ndarray:
    """Boolean (N, H, W) foreground: matte > level, dilated by a disk of radius `margin` pixels."""
    fg = np.asarray(mattes, np.float32) > level
    if margin <= 0:
        return fg
    yy, xx = np.mgrid[-margin : margin + 1, -margin : margin + 1]
    disk = (xx**2 + yy**2) <= margin**2
    return ndimage.binary_dilation(fg, structure=disk[None])


def background_fraction(
    support: sparse.csr_matrix, rows: np.ndarray, x: np.ndarray, y: np.ndarray, masks: np.ndarray
) -> np.ndarray:
    """Per realisation, the fraction of its support (layer-1 realisations; `support` rows over R^1) off the
    foreground. rows, x, y: each layer-1 realisation's image row in `masks` and its pixel."""
    off = (~masks[np.asarray(rows), np.asarray(y), np.asarray(x)]).astype(np.float64)
    size = np.asarray(support.sum(1)).ravel()
    return np.asarray(support @ off).ravel() / np.maximum(size, 1.0)


def layer_fractions(
    reals: Sequence, rows: np.ndarray, masks: np.ndarray, majority: float = 0.5, n_parts: Sequence[int] | None = None
) -> pd.DataFrame:
    """One row per layer of learned realisations (`pipeline.chop.layers.Realisations`, layer 1 first, supports over
    reals[0]): realisations and the fraction of them that are background, parts with a realisation and the
    fraction of those whose realisations are mostly background. rows: each layer-1 realisation's image row in
    `masks`. n_parts: the selected parts per layer (a part without a realisation counts in neither fraction)."""
    r1 = reals[0]
    out = []
    for layer, r in enumerate(reals, start=1):
        frac = background_fraction(r.support, rows, r1.x, r1.y, masks)
        bg = frac > majority
        per_part = pd.Series(bg).groupby(np.asarray(r.part)).mean()
        out.append(
            {
                "layer": layer,
                "parts": int(n_parts[layer - 1]) if n_parts is not None else int(per_part.size),
                "parts_used": int(per_part.size),
                "realisations": len(frac),
                "background_realisations": float(bg.mean()) if len(bg) else float("nan"),
                "background_parts": float((per_part > majority).mean()) if per_part.size else float("nan"),
            }
        )
    return pd.DataFrame(out)
