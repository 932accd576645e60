"""Random grasping scenes (thesis Section 5.3.3 steps 1 and 2; Section 5.4; Table 5.1; Figure 5.8): the draws.

`sample_scenes` draws, per scene: an object of the catalogue; its placement by the object's rule (`upright_turn`:
upright with a uniform turn about gravity; `random`: any orientation, for mugs and cups; `in_water_cup`: standing in
a cup, for utensils); a position uniform in the 10 x 10 cm square at the table's centre; a scale factor in
[0.9, 1.1]; a weight uniform in the class's Table 5.1 range; a friction coefficient uniform in [0.5, 1]; and 20
camera poses (elevation 30-57 deg, azimuth 0-2pi, distance 45-75 cm from the table centre, looking at a random point
of the square), one of them the reference view that feeds the generative model.  The fixed 'robot' camera (the red
point of Figure 5.8) is `robot_camera`.

The rows are SCENE_SCHEMA's (`pipeline.sim.scenes`, which builds and settles the scene a row describes); the
settled-state columns are left empty here.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from pipeline.core.transforms import random_quat, yaw_quat
from pipeline.sim.scenes import SCENE_SCHEMA, weight_range_g

PLACEMENTS = ("upright_turn", "random", "in_water_cup")


@dataclass(frozen=True)
class SceneRanges:
    """The ranges of Sections 5.3.3 and 5.4 (config `sim.scenes`)."""

    square: float = 0.10  # side of the centre square, m
    scale: tuple[float, float] = (0.9, 1.1)
    friction: tuple[float, float] = (0.5, 1.0)
    elevation_deg: tuple[float, float] = (30.0, 57.0)
    azimuth: tuple[float, float] = (0.0, 2 * math.pi)
    distance: tuple[float, float] = (0.45, 0.75)
    views: int = 20

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any]) -> SceneRanges:
        keys = {"square", "scale", "friction", "elevation_deg", "distance", "views"}
        kw = {k: (tuple(v) if isinstance(v, list) else v) for k, v in cfg.items() if k in keys}
        return cls(**kw)


def sample_cameras(rng: np.random.Generator, n: int, ranges: SceneRanges = SceneRanges()) -> dict[str, np.ndarray]:
    """n camera poses of Section 5.3.3 step 2: elevation, azimuth, distance, look-at point in the square."""
    el = np.deg2rad(rng.uniform(*ranges.elevation_deg, size=n))
    az = rng.uniform(*ranges.azimuth, size=n)
    dist = rng.uniform(*ranges.distance, size=n)
    half = ranges.square / 2
    target = np.column_stack([rng.uniform(-half, half, size=(n, 2)), np.zeros(n)])
    return {"azimuth": az, "elevation": el, "distance": dist, "target": target}


def robot_camera(azimuth: float, elevation_deg: float, distance: float) -> dict[str, np.ndarray]:
    """The fixed camera of the real robot (Boris; the red point of Figure 5.8), looking at the table centre; the
    pose is config `sim.robot_camera`."""
    return {
        "azimuth": np.array([azimuth]),
        "elevation": np.deg2rad([elevation_deg]),
        "distance": np.array([distance]),
        "target": np.zeros((1, 3)),
    }


def sample_scenes(
    catalog: pd.DataFrame,
    n: int,
    rng: np.random.Generator,
    *,
    split: str,
    shard: int,
    ranges: SceneRanges = SceneRanges(),
    seed: int = 0,
) -> pd.DataFrame:
    """n scenes over the catalogue's objects of `split` (each object equally likely), as a SCENE_SCHEMA table.

    The settled-state columns are left empty (null): `settle_row` fills them (the sample_scenes stage does)."""
    objs = catalog[catalog["split"] == split] if "split" in catalog else catalog
    if objs.empty:  # never borrow another split's objects: test scenes of training objects would be a leak
        have = sorted(catalog["split"].unique()) if "split" in catalog else []
        raise ValueError(
            f"split {split!r} has no objects in the catalogue (splits present: {have}); "
            "add objects of that split (objects.counts / objects.test_fraction) or drop the split's shards"
        )
    rows = []
    half = ranges.square / 2
    for i in range(n):
        obj = objs.iloc[int(rng.integers(len(objs)))].to_dict()
        placement = str(obj.get("placement") or "upright_turn")
        if placement not in PLACEMENTS:
            placement = "upright_turn"
        quat = random_quat(rng) if placement == "random" else yaw_quat(rng.uniform(0, 2 * math.pi))
        lo, hi = weight_range_g(obj)
        cams = sample_cameras(rng, ranges.views, ranges)
        rows.append(
            {
                "scene_id": f"{split}-{shard:03d}-{i:04d}",
                "split": split,
                "shard": shard,
                "index": i,
                "object_id": str(obj["object_id"]),
                "class_name": str(obj["class_name"]),
                "model_path": str(obj.get("model_path", "")),
                "placement": placement,
                "scale": rng.uniform(*ranges.scale),
                "mass_kg": rng.uniform(lo, hi) / 1000.0,
                "friction": rng.uniform(*ranges.friction),
                "pos_x": rng.uniform(-half, half),
                "pos_y": rng.uniform(-half, half),
                "quat": quat.tolist(),
                "settled_pos": None,
                "settled_quat": None,
                "cup_pos": None,
                "settled_after_s": math.nan,
                "settled_speed": math.nan,
                "at_rest": None,
                "cam_azimuth": cams["azimuth"].tolist(),
                "cam_elevation": cams["elevation"].tolist(),
                "cam_distance": cams["distance"].tolist(),
                "cam_target": cams["target"].tolist(),
                "reference_view": int(rng.integers(ranges.views)),
                "seed": int(seed),
            }
        )
    return pd.DataFrame(rows, columns=SCENE_SCHEMA.names)
