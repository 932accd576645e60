"""Silhouettes of the object set: the `objects` shape dataset of Part I (Sections 3.4.3-3.4.4), binary images of every
object of Section 5.4 from many views."""

from __future__ import annotations

import math
from collections.abc import Mapping

import cv2
import numpy as np
import pandas as pd
import trimesh

from pipeline.core.transforms import view_rotation
from pipeline.shapes.datasets import Shapes


def silhouettes(mesh: trimesh.Trimesh, azimuth: float, elevation: float, sizes, supersample: int = 4,
                margin: float = 0.08) -> list[np.ndarray]:  # fmt: skip
    """Binary silhouettes (uint8, 0/255) at each of `sizes`, orthographic view, object centred, filling the frame.

    Projecting the triangles that face the camera and filling each one (OpenCV fillConvexPoly) is exact for a
    closed mesh and needs no GL; one polygon per call, since a multi-polygon fill is even-odd and overlapping
    triangles would cancel. Rendered once at `supersample` x the largest size, then area-averaged to each size and
    thresholded at a quarter coverage.
    """
    R = view_rotation(azimuth, elevation)
    v = (mesh.vertices - mesh.bounds.mean(axis=0)) @ R.T
    xy = v[:, :2]
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    centre, span = (lo + hi) / 2, float(np.max(hi - lo)) + 1e-9
    big = int(max(sizes)) * supersample
    px = (xy - centre) * (big * (1 - 2 * margin) / span) + big / 2
    px[:, 1] = big - px[:, 1]  # image rows grow downwards
    facing = mesh.face_normals @ R[2] < 0  # towards the camera (R[2] is the viewing direction)
    tris = np.round(px[mesh.faces[facing]] * 16).astype(np.int32)  # 4 fractional bits (shift=4)
    img = np.zeros((big, big), np.uint8)
    for tri in tris:
        cv2.fillConvexPoly(img, tri, 255, lineType=cv2.LINE_8, shift=4)
    out = []
    for size in sizes:
        small = cv2.resize(img, (size, size), interpolation=cv2.INTER_AREA) if size != big else img
        # a pixel is shape when a quarter of it is covered, so a utensil seen edge-on (3-5 mm thick at ~8 mm
        # pixels) stays a line; an image that would still come out empty keeps every covered pixel
        mask = small >= 64
        if not mask.any():
            mask = small > 0
        out.append(np.where(mask, 255, 0).astype(np.uint8))
    return out


def silhouette(mesh: trimesh.Trimesh, azimuth: float, elevation: float, size: int, **kw) -> np.ndarray:
    """One binary silhouette (see `silhouettes`)."""
    return silhouettes(mesh, azimuth, elevation, [size], **kw)[0]


def silhouette_views(n_azimuth: int, elevations_deg) -> list[tuple[float, float]]:
    """(azimuth, elevation) in radians: n_azimuth evenly spaced turns at each elevation (Section 3.4.3 views)."""
    return [(2 * math.pi * k / n_azimuth, math.radians(e)) for e in elevations_deg for k in range(n_azimuth)]


def silhouette_dataset(catalog: pd.DataFrame, meshes: Mapping[str, trimesh.Trimesh], views, sizes) -> list:
    """The `objects` shape dataset at each of `sizes`: a list of `pipeline.shapes.datasets.Shapes` (table + N x s x s).

    Split follows the object's split (test objects are unseen objects); label = class index; extra columns
    object_id, view_azimuth, view_elevation (radians).
    """
    rows, images = [], [[] for _ in sizes]
    for obj in catalog.itertuples():
        mesh = meshes[obj.object_id]
        for az, el in views:
            for k, im in enumerate(silhouettes(mesh, az, el, sizes)):
                images[k].append(im)
            rows.append({"id": len(rows), "split": obj.split, "label": int(obj.class_index),
                         "class_name": obj.class_name, "object_id": obj.object_id,
                         "view_azimuth": float(az), "view_elevation": float(el)})  # fmt: skip
    table = pd.DataFrame(rows, columns=["id", "split", "label", "class_name", "object_id", "view_azimuth",
                                        "view_elevation"])  # fmt: skip
    return [Shapes(table, np.stack(im) if im else np.zeros((0, s, s), np.uint8)) for im, s in zip(images, sizes)]
