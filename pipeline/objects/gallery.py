"""Pictures of the object set: shaded meshes (Figure 5.7 style) and coloured convex parts (Figure 5.10 style)."""

from __future__ import annotations

import math

import numpy as np
import trimesh


def _shade(ax, mesh: trimesh.Trimesh, color, elev: float = 20, azim: float = -60) -> None:
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    tris = mesh.vertices[mesh.faces]
    light = np.array([0.4, -0.5, 0.8])
    light /= np.linalg.norm(light)
    shade = 0.35 + 0.65 * np.clip(mesh.face_normals @ light, 0, 1)
    rgb = np.clip(np.asarray(color)[None, :3] * shade[:, None], 0, 1)
    ax.add_collection3d(Poly3DCollection(tris, facecolors=rgb, edgecolors="none", linewidths=0))
    lo, hi = mesh.bounds
    c, s = (lo + hi) / 2, float(np.max(hi - lo)) / 2
    ax.set_xlim(c[0] - s, c[0] + s)
    ax.set_ylim(c[1] - s, c[1] + s)
    ax.set_zlim(c[2] - s, c[2] + s)
    ax.set_box_aspect((1, 1, 1))
    ax.view_init(elev=elev, azim=azim)
    ax.set_axis_off()


def gallery(items: list[tuple[str, trimesh.Trimesh | list[trimesh.Trimesh]]], title: str, cols: int = 5):
    """A grid of shaded meshes (Figure 5.7 style), or of coloured convex parts (Figure 5.10 style)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = max(1, math.ceil(len(items) / cols))
    fig = plt.figure(figsize=(cols * 2.2, rows * 2.3))
    cmap = plt.get_cmap("tab20")
    for k, (label, geom) in enumerate(items):
        ax = fig.add_subplot(rows, cols, k + 1, projection="3d")
        parts = geom if isinstance(geom, list) else [geom]
        whole = trimesh.util.concatenate(parts) if len(parts) > 1 else parts[0]
        for j, part in enumerate(parts):
            color = cmap(j % 20) if len(parts) > 1 else (0.75, 0.72, 0.65)
            _shade(ax, part, color)
        lo, hi = whole.bounds
        c, s = (lo + hi) / 2, float(np.max(hi - lo)) / 2
        ax.set_xlim(c[0] - s, c[0] + s)
        ax.set_ylim(c[1] - s, c[1] + s)
        ax.set_zlim(c[2] - s, c[2] + s)
        ax.set_title(label, fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def import_gallery(items: list[tuple[str, trimesh.Trimesh, trimesh.Trimesh, str]], title: str, per_row: int = 3):
    """Imported meshes as the user gave them (grey-blue) beside what the object set holds (sand), with the recorded
    repair written under each pair (`external.robust_repair`); items are (label, original, repaired, repair)."""
    import textwrap

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    per_row = max(1, min(per_row, len(items)))
    rows = max(1, math.ceil(len(items) / per_row))
    fig = plt.figure(figsize=(per_row * 4.4, rows * 3.4))
    if not items:
        fig.text(0.5, 0.5, "no imported objects (objects.external)", ha="center", va="center")
    for k, (label, original, repaired, repair) in enumerate(items):
        for j, (mesh, color, what) in enumerate(((original, (0.55, 0.62, 0.75), "as given"),
                                                 (repaired, (0.75, 0.72, 0.65), "imported"))):  # fmt: skip
            ax = fig.add_subplot(rows, 2 * per_row, 2 * k + j + 1, projection="3d")
            _shade(ax, mesh, color)
            ax.set_title(f"{label}: {what}", fontsize=7)
        col, row = k % per_row, k // per_row
        note = textwrap.fill(repair or "no repair needed", 70)
        fig.text((col + 0.5) / per_row, 1 - (row + 0.97) / rows, note, ha="center", va="bottom", fontsize=5.5)
    fig.suptitle(title, fontsize=10)
    return fig
