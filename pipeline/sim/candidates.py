"""Candidate grasps, the executor's input: their format, the `random` source and scripted grasps.

The `random` source (the random baseline of 5.5's comparisons; `generate_grasps` with `sim.candidate_source:
random`) draws approach directions around the object's reference-view point cloud (Section 5.3.3 step 3 uses GM
instead), with the hand's preshapes of pipeline.sim.hand.  A candidate is 10 waypoints (Section 5.3.3:
"typically n = 10") of 27 numbers each plus the closing actuator targets, and one randomly associated camera view
(5.3.3 step 4).

`side_power_grasp` and `top_pinch_grasp` are scripted grasps with known outcomes, used by tests and benchmarks.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pandas as pd
import pyarrow as pa

from pipeline.sim import hand as H
from pipeline.sim.scenes import geom_lowest_z

NWAYPOINTS = 10

CANDIDATE_SCHEMA = pa.schema(
    [
        ("scene_id", pa.string()),
        ("candidate_id", pa.int32()),
        ("source", pa.string()),
        ("grasp_type", pa.string()),
        ("view", pa.int32()),  # the associated camera view (5.3.3 step 4)
        ("waypoints", pa.list_(pa.float64(), NWAYPOINTS * H.NWAYPOINT)),  # 10 x 27, MuJoCo control order
        ("close_ctrl", pa.list_(pa.float64(), H.NCTRL)),
        ("log_likelihood", pa.float64()),  # NaN for the random source
    ]
)


def _approach(
    grip_pos: np.ndarray, rot: np.ndarray, direction: np.ndarray, distance: float, ctrl: np.ndarray
) -> np.ndarray:
    """10 waypoints moving the grasp frame along `direction` (unit, towards the object) onto the grip pose."""
    a = np.linspace(0.0, 1.0, NWAYPOINTS)[:, None]
    palm = grip_pos[None] - direction[None] * distance * (1 - a)
    pos, quat = H.wrist_from_palm(palm, np.repeat(rot[None], NWAYPOINTS, 0))
    return H.waypoint(pos, quat, np.repeat(np.asarray(ctrl)[None], NWAYPOINTS, 0))


def side_power_grasp(
    centre_xy, radius: float, height: float, gap: float = 0.005, back: float = 0.15, along: float = -0.03
) -> tuple[np.ndarray, np.ndarray]:
    """Scripted power grasp of an upright cylinder from the +x side: palm facing -x at `height` above the table,
    fingers horizontal along +y (shifted by `along` so they wrap the far side), little finger down, thumb up.
    Returns (10 x 27 waypoints, closing targets)."""
    xg, yg = np.array([0, 1.0, 0]), np.array([0, 0, -1.0])
    zg = np.cross(xg, yg)
    rot = np.column_stack([xg, yg, zg])
    grip = np.array([centre_xy[0], centre_xy[1] + along, height]) - zg * (radius + gap)
    return _approach(grip, rot, zg, back, H.OPEN), H.CLOSED.copy()


def top_pinch_grasp(
    point, yaw: float = 0.0, back: float = 0.12, offset=(0.095, -0.011, 0.03)
) -> tuple[np.ndarray, np.ndarray]:
    """Scripted top-down pinch (thumb against index and middle fingertips) of a small object whose pinch point is
    `point`: palm facing down, fingers along yaw.  Returns (waypoints, closing targets)."""
    xg = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    zg = np.array([0, 0, -1.0])
    yg = np.cross(zg, xg)
    rot = np.column_stack([xg, yg, zg])
    grip = np.asarray(point, float) - rot @ np.asarray(offset)
    return _approach(grip, rot, zg, back, H.PINCH_OPEN), H.PINCH_CLOSED.copy()


class Clearance:
    """Lowest point of the hand's collision geoms above the table (z = 0) for a wrist pose and finger targets:
    the random source uses it to drop grasps that would plough into the table at the grip."""

    def __init__(self):
        self._lowest = geom_lowest_z
        self.model = H.hand_model()
        self.data = mujoco.MjData(self.model)
        fk = H.HandFK(self.model)
        self.geoms = fk.geom_ids
        self._kin = mujoco.mj_kinematics

    def __call__(self, w: np.ndarray) -> float:
        d = self.data
        d.qpos[:3], d.qpos[3:7], d.qpos[7:31] = w[H.POS], w[H.QUAT], H.ctrl_to_joints(w[H.CTRL])
        self._kin(self.model, d)
        return min(self._lowest(self.model, d, int(g)) for g in self.geoms)


def random_candidates(
    points: np.ndarray,
    normals: np.ndarray,
    rng: np.random.Generator,
    n: int,
    *,
    n_views: int = 1,
    approach_distance: float = 0.15,
    direction_noise: float = 0.3,
    standoff: tuple[float, float] = (0.0, 0.015),
    min_height: float = 0.015,
    grasp_types: tuple[str, ...] = ("power", "pinch"),
    max_tries: int = 50,
    min_clearance: float = 0.002,
    wrap_offset: float = 0.03,
) -> dict[str, np.ndarray]:
    """The `random` candidate source: n grasps from approach directions around a point cloud (world frame).

    Each: an approach direction aimed at the cloud's centroid from a uniform azimuth and an elevation uniform in
    [-10, 90] deg (never from below the table), perturbed by `direction_noise`; the palm meets the cloud where the
    approach line (a 1.5 cm tube around it, aimed at a random cloud point near the centroid's height) first hits
    it.  Power: the palm stops at a random standoff, shifted back by `wrap_offset` along the fingers so they wrap
    past the middle; the finger direction is horizontal for half the side approaches, else a uniform spin.
    Pinch: the pinch point of the preshape 1.5 cm inside the surface.  Open targets on the approach, closed
    targets to squeeze.  Draws whose palm path dips below `min_height`, or whose hand at the grip (open or closed)
    reaches below `min_clearance` above the table (forward kinematics), are redrawn (`max_tries`, then the last
    draw is kept).  A single view has no back: approaching the unseen side, the palm stops where the seen half
    mirrored about the aim line would be (normals, towards the sensor, tell the sides apart).
    """
    clearance = Clearance()
    points = np.asarray(points, float)
    normals = np.asarray(normals, float)
    if len(points) == 0:
        raise ValueError("random candidates need a non-empty point cloud")
    centre = points.mean(axis=0)
    wps = np.empty((n, NWAYPOINTS, H.NWAYPOINT))
    close = np.empty((n, H.NCTRL))
    types = np.empty(n, dtype=object)
    for i in range(n):
        kind = grasp_types[int(rng.integers(len(grasp_types)))]  # drawn once, so rejections keep the type mix
        for _ in range(max_tries):
            az = rng.uniform(0, 2 * np.pi)
            el = np.deg2rad(rng.uniform(-10, 90))
            d = -np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])  # towards the object
            d += direction_noise * 0.3 * rng.normal(size=3)
            d /= np.linalg.norm(d)
            if d[2] > 0.2:  # approaching upwards means coming from under the table
                continue
            aim = points[int(rng.integers(len(points)))]
            aim = np.array([centre[0], centre[1], aim[2]]) if abs(d[2]) < 0.7 else np.array([*aim[:2], centre[2]])
            rel = points - aim
            along = rel @ d
            radial = np.linalg.norm(rel - along[:, None] * d, axis=1)
            tube = radial < 0.015
            if not tube.any():
                continue
            if normals[tube].mean(axis=0) @ d < 0:  # the seen surface faces the hand: stop at it
                surface = aim + d * along[tube].min()
            else:  # coming from the unseen back: assume the object mirrors its seen half about the aim line
                surface = aim - d * np.abs(along[tube]).max()
            ref = np.array([0, 0, 1.0]) if abs(d[2]) < 0.9 else np.array([1.0, 0, 0])
            x = np.cross(d, ref)
            x /= np.linalg.norm(x)
            if not (kind == "power" and abs(d[2]) < 0.7 and rng.random() < 0.5):
                spin = rng.uniform(0, 2 * np.pi)
                x = np.cos(spin) * x + np.sin(spin) * np.cross(d, x)
            elif rng.random() < 0.5:
                x = -x
            rot = np.column_stack([x, np.cross(d, x), d])
            if kind == "pinch":
                grip = surface + d * 0.015 - rot @ np.array([0.095, -0.011, 0.03])
                opened, closed = H.PINCH_OPEN, H.PINCH_CLOSED
            else:
                grip = surface - d * rng.uniform(*standoff) - x * wrap_offset
                opened, closed = H.OPEN, H.CLOSED
            w = _approach(grip, rot, d, approach_distance, opened)
            palm_path = grip[None] - d[None] * approach_distance * (1 - np.linspace(0, 1, NWAYPOINTS))[:, None]
            if palm_path[:, 2].min() < min_height:
                continue
            shut = w[-1].copy()
            shut[H.CTRL] = closed
            if clearance(w[-1]) < min_clearance or clearance(shut) < min_clearance:
                continue  # the hand would hit the table at the grip, open or closed
            break
        wps[i], close[i], types[i] = w, closed, kind
    return {
        "waypoints": wps,
        "close_ctrl": close,
        "grasp_type": types.astype(str),
        "view": rng.integers(0, max(n_views, 1), size=n).astype(np.int32),
    }


def candidates_table(scene_id: str, cand: dict[str, np.ndarray], source: str = "random") -> pd.DataFrame:
    n = len(cand["waypoints"])
    return pd.DataFrame(
        {
            "scene_id": scene_id,
            "candidate_id": np.arange(n, dtype=np.int32),
            "source": source,
            "grasp_type": cand["grasp_type"],
            "view": cand["view"],
            "waypoints": list(cand["waypoints"].reshape(n, -1)),
            "close_ctrl": list(cand["close_ctrl"]),
            "log_likelihood": cand.get("log_likelihood", np.full(n, np.nan)),
        }
    )


def unpack(df: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    """(K, 10, 27) waypoints and (K, 20) closing targets from a candidates table."""
    w = (
        np.stack(df["waypoints"].to_numpy()).reshape(len(df), NWAYPOINTS, H.NWAYPOINT)
        if len(df)
        else np.zeros((0, NWAYPOINTS, H.NWAYPOINT))
    )
    c = np.stack(df["close_ctrl"].to_numpy()) if len(df) else np.zeros((0, H.NCTRL))
    return w, c
