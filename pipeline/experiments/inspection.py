"""What the hierarchy found in one image: its top-layer realisations projected back to layer-1 features.

A realisation R^l's graph G^l_j (Section 3.1) lists its children at layer l-1; following children down to layer 1
gives the edge features (x, y, orientation) that support it. Each top-layer realisation is drawn in its own colour
with the Gabor visualisation filters of Figure 3.5 (as the vocabulary pictures draw parts, Figure 3.1), over the
faint input image.
"""

from __future__ import annotations

import numpy as np
import pandas as pd


def project_to_layer1(realisations: pd.DataFrame, layer: int, rids) -> pd.DataFrame:
    """Layer-1 support of the given layer-`layer` realisations: columns root (the rid asked for), x, y, part.

    `realisations` has columns layer, rid, x, y, part, children (list of rids of layer-1 below), as
    `pipeline.chop.inference.infer` returns. Shared children are listed once per root.
    """
    front = pd.DataFrame({"root": np.asarray(rids, dtype=np.int64), "rid": np.asarray(rids, dtype=np.int64)})
    for l in range(layer, 1, -1):
        r = realisations.loc[realisations.layer == l, ["rid", "children"]]
        front = front.merge(r, on="rid", how="inner").explode("children")
        front = front.dropna(subset=["children"])
        front = pd.DataFrame({"root": front.root.to_numpy(), "rid": front.children.to_numpy(dtype=np.int64)})
        front = front.drop_duplicates()
    base = realisations.loc[realisations.layer == 1, ["rid", "x", "y", "part"]]
    return front.merge(base, on="rid", how="inner")[["root", "x", "y", "part"]].reset_index(drop=True)


def render(image: np.ndarray, support: pd.DataFrame, gabors: np.ndarray) -> np.ndarray:
    """An RGB float image: the input at 25% grey, each root's layer-1 features stamped in its colour."""
    import matplotlib

    h, w = image.shape
    half = gabors.shape[1] // 2
    canvas = np.zeros((h + 2 * half, w + 2 * half, 3))
    roots = list(dict.fromkeys(support.root))
    cmap = matplotlib.colormaps["tab20"]
    for i, root in enumerate(roots):
        colour = np.asarray(cmap(i % 20)[:3])
        for x, y, part in support.loc[support.root == root, ["x", "y", "part"]].itertuples(index=False):
            patch = gabors[int(part)][..., None] * colour  # drawing only, a handful of stamps
            sl = canvas[int(y) : int(y) + 2 * half + 1, int(x) : int(x) + 2 * half + 1]
            np.maximum(sl, patch[: sl.shape[0], : sl.shape[1]], out=sl)
    canvas = canvas[half : half + h, half : half + w]
    grey = 0.25 * (image.astype(float) / 255.0)[..., None]
    return np.clip(np.maximum(canvas, grey), 0, 1)


def figure(images: list[np.ndarray], supports: list[pd.DataFrame], titles: list[str], gabors: np.ndarray):
    """One row per image: the input, and its top-layer realisations projected to layer 1."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(images)
    fig, axes = plt.subplots(n, 2, figsize=(5, 2.5 * n), squeeze=False)
    for row, (img, sup, title) in enumerate(zip(images, supports, titles)):
        axes[row, 0].imshow(img, cmap="gray")
        axes[row, 0].set_title("input", fontsize=8)
        axes[row, 1].imshow(render(img, sup, gabors), interpolation="nearest")
        axes[row, 1].set_title(title, fontsize=8)
        for ax in axes[row]:
            ax.axis("off")
    fig.tight_layout()
    return fig
