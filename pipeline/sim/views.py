"""A view's record, shared by the stages that render views (scenes, demonstrations, the trial's robot camera) and
those that read them: the camera fields, VIEW_SCHEMA, and the decoders of its cloud and colourised image."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import pyarrow as pa

from pipeline.core import transforms as T
from pipeline.sim import camera as C

#: A view's camera: pose, intrinsics and depth backend (scene views here, demonstration views in grasping.demo_views).
CAMERA_FIELDS = [
    ("eye", pa.list_(pa.float64(), 3)),  # camera position, world, m
    ("quat", pa.list_(pa.float64(), 4)),  # camera-to-world rotation (w, x, y, z); camera looks along -z, y up
    ("target", pa.list_(pa.float64(), 3)),
    ("azimuth", pa.float64()),
    ("elevation", pa.float64()),
    ("distance", pa.float64()),
    ("fx", pa.float64()),
    ("fy", pa.float64()),
    ("cx", pa.float64()),
    ("cy", pa.float64()),
    ("width", pa.int32()),
    ("height", pa.int32()),
    ("backend", pa.string()),
]


VIEW_SCHEMA = pa.schema(
    [
        ("scene_id", pa.string()),
        ("view", pa.int32()),  # 0..V-1; -1 = the fixed robot camera
        ("reference", pa.bool_()),
        *CAMERA_FIELDS,
        ("object_valid_fraction", pa.float64()),  # of the pixels seeing the object, those with a reading after noise
        ("n_object_pixels", pa.int32()),  # object pixels with a reading (the cloud's size where it is kept)
        ("shift", pa.list_(pa.float64(), 3)),  # Figure 5.9 calibration shift of this cloud, m
        ("n_points", pa.int32()),  # object cloud stored (0 when not kept)
        ("points", pa.binary()),  # float32 (n_points, 3), world frame, shift applied
        ("normals", pa.binary()),  # float32 (n_points, 3), towards the sensor (PCA over `camera.normal_neighbours`)
        ("image_size", pa.int32()),
        ("image", pa.binary()),  # uint8 (S, S, 3): depth, mean curvature, Gaussian curvature (5.3)
    ]
)


def camera_record(eye, rot, target, azimuth, elevation, distance, intr: C.Intrinsics, backend: str) -> dict[str, Any]:
    """The CAMERA_FIELDS of one view (scene and demonstration views alike)."""
    return {
        "eye": [float(x) for x in eye],
        "quat": [float(x) for x in T.mat_to_quat(rot)],
        "target": [float(x) for x in target],
        "azimuth": float(azimuth),
        "elevation": float(elevation),
        "distance": float(distance),
        "fx": intr.f,
        "fy": intr.f,
        "cx": intr.cx,
        "cy": intr.cy,
        "width": intr.width,
        "height": intr.height,
        "backend": backend,
    }


def view_record(scene_id, v: int, reference: bool, camera: dict[str, Any], view, fields, pts, nrm) -> dict[str, Any]:
    """One VIEW_SCHEMA row: the camera (`camera_record`), the object's cloud, the
    colourised image."""
    n_seen = int(view.mask.sum())
    return {
        "scene_id": scene_id,
        "view": v,
        "reference": reference,
        **camera,
        "object_valid_fraction": n_seen / view.object_pixels if view.object_pixels else 0.0,
        "n_object_pixels": n_seen,
        "shift": [float(x) for x in fields.shift],
        "n_points": len(pts),
        "points": np.ascontiguousarray(pts, np.float32).tobytes(),
        "normals": np.ascontiguousarray(nrm, np.float32).tobytes(),
        "image_size": int(view.image.shape[0]),
        "image": view.image.tobytes(),
    }


def decode_cloud(row: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """(n, 3) float32 points and normals (world frame) of a row of VIEW_SCHEMA or grasping.demo_views.DEMO_VIEW_SCHEMA."""
    n = int(row["n_points"])
    return (
        np.frombuffer(row["points"], np.float32).reshape(n, 3),
        np.frombuffer(row["normals"], np.float32).reshape(n, 3),
    )


def decode_image(row: Mapping[str, Any]) -> np.ndarray:
    s = int(row["image_size"])
    return np.frombuffer(row["image"], np.uint8).reshape(s, s, 3)
