"""Seven views of each demonstrated scene, Figure 5.3 and the demonstrations' MCAP log (thesis 5.2.5).

Section 5.2.5: GM "was trained with ten example grasps, as shown in Figure 5.3. For each grasp, seven views of the
considered object were acquired", 70 (grasp, view) models in all.

- `render_views` renders 7 views of each demonstrated scene (`pipeline.grasping.generative.demonstration`) in the object's
  settled pose with the simulated depth sensor (`pipeline.sim.camera`): object clouds in the world frame with their
  camera poses (`DEMO_VIEW_SCHEMA`, `decode_cloud`), the data the generative model learns its 70 models from.
- `link_geoms`, `point_link_distance`, `contact_points`: the hand's links at the grip, and the cloud points within
  Eq. 5.4's delta of each.
- `figure_demonstrations` (Figure 5.3: object, final hand pose, the contact points of each link in colour) and
  `write_mcap` (hand frames along each demonstration, for Foxglove).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import pandas as pd
import pyarrow as pa

from pipeline.core import transforms as T
from pipeline.grasping.generative.demo_recording import phase_steps, settled_grip
from pipeline.grasping.generative.demonstration import scene_of
from pipeline.grasping.generative.grasp_types import hand_fk
from pipeline.sim import hand as H
from pipeline.sim import rollout as R
from pipeline.sim import scenes as S
from pipeline.sim.views import CAMERA_FIELDS, camera_record, decode_cloud


def _f64(n: int) -> pa.DataType:
    return pa.list_(pa.float64(), n)


# ----------------------------------------------------------------------------------------------
# Seven views of each demonstrated scene (5.2.5)
# ----------------------------------------------------------------------------------------------
DEMO_VIEW_SCHEMA = pa.schema(
    [
        ("grasp_type_index", pa.int32()),
        ("grasp_type", pa.string()),
        ("scene_id", pa.string()),
        ("object_id", pa.string()),
        ("view", pa.int32()),  # 0..6
        *CAMERA_FIELDS,  # as the scene views' (sim.stages.VIEW_SCHEMA)
        ("n_object_pixels", pa.int32()),
        ("shift", _f64(3)),  # Figure 5.9 calibration shift of this cloud, m
        ("n_points", pa.int32()),
        ("points", pa.binary()),  # float32 (n_points, 3), world frame (decode_cloud)
        ("normals", pa.binary()),  # float32 (n_points, 3), towards the sensor
    ]
)


def render_views(
    demos: pd.DataFrame,
    seed: int,
    *,
    backend: str = "ray",
    root: str | Path = ".",
    intrinsics=None,
    noise=None,
    normal_neighbours: int = 16,
) -> pd.DataFrame:
    """The (grasp, view) clouds the generative model learns from (5.2.5: 7 views per demonstration, 70 models):
    each found demonstration's scene without the hand, the object in its settled pose (`object_pos/quat`, the
    pose before the grasp), rendered from the row's cameras (`view_cameras`) by the simulated depth sensor with
    its noise model (`pipeline.sim.camera`).  Noise is drawn from a generator per (seed, type, view)."""
    from pipeline.core.seeds import rng_for
    from pipeline.sim import camera as C
    from pipeline.sim.catalog import object_source
    from pipeline.sim.depth_noise import NoiseModel

    intr = intrinsics or C.Intrinsics()
    noise = noise or NoiseModel()
    rows = []
    for _, demo in demos[demos["found"].astype(bool)].iterrows():
        row = scene_of(demo)
        scene = S.build_scene(row, object_source(row, root), with_hand=False, offscreen=(intr.width, intr.height),
                              camera_fovy=intr.fovy_deg)  # fmt: skip
        qpos = scene.model.qpos0.copy()
        qpos[scene.object_qpos : scene.object_qpos + 3] = demo["object_pos"]
        qpos[scene.object_qpos + 3 : scene.object_qpos + 7] = demo["object_quat"]
        eyes, targets = C.view_poses(row)
        with C.DepthCamera(scene, intr, backend) as cam:
            cam.set_state(qpos)
            for v in range(len(eyes)):
                rng = rng_for(seed, "demo_views", str(demo["grasp_type"]), v)
                frame = cam.frame(eyes[v], targets[v])
                depth = cam.noisy(frame, rng, noise)
                cloud = C.object_cloud(cam, frame, depth, rng, noise, normal_neighbours)
                rows.append(
                    {
                        "grasp_type_index": int(demo["grasp_type_index"]),
                        "grasp_type": str(demo["grasp_type"]),
                        "scene_id": str(demo["scene_id"]),
                        "object_id": str(demo["object_id"]),
                        "view": v,
                        **camera_record(
                            eyes[v],
                            frame.rot,
                            targets[v],
                            row["cam_azimuth"][v],
                            row["cam_elevation"][v],
                            row["cam_distance"][v],
                            intr,
                            backend,
                        ),  # fmt: skip
                        "n_object_pixels": int(cloud["mask"].sum()),
                        "shift": [float(x) for x in cloud["shift"]],
                        "n_points": len(cloud["points"]),
                        "points": np.ascontiguousarray(cloud["points"], np.float32).tobytes(),
                        "normals": np.ascontiguousarray(cloud["normals"], np.float32).tobytes(),
                    }
                )
    return pd.DataFrame(rows, columns=DEMO_VIEW_SCHEMA.names)


# ----------------------------------------------------------------------------------------------
# Hand links at the grip: geometry for the figure (and a plain point-to-link distance)
# ----------------------------------------------------------------------------------------------
def link_geoms(wrist_pos, wrist_quat, joints) -> list[dict]:
    """The hand's collision geoms (capsules and boxes; the forearm mesh as its vertex box) at one configuration:
    per geom its link (body) name, type, world centre and rotation, and size."""
    fk = hand_fk()
    m = fk.model
    xp, xm = fk(np.asarray(wrist_pos, float)[None], np.asarray(wrist_quat, float)[None], np.asarray(joints)[None])
    gp, gr = fk.geom_poses(xp, xm)
    out = []
    for i, g in enumerate(fk.geom_ids):
        kind = int(m.geom_type[g])
        size = m.geom_size[g].copy()
        centre, rot = gp[0, i], gr[0, i]
        if kind == int(mujoco.mjtGeom.mjGEOM_MESH):
            mid = m.geom_dataid[g]
            v = m.mesh_vert[m.mesh_vertadr[mid] : m.mesh_vertadr[mid] + m.mesh_vertnum[mid]]
            lo, hi = v.min(axis=0), v.max(axis=0)
            centre, size, kind = centre + rot @ ((lo + hi) / 2), (hi - lo) / 2, int(mujoco.mjtGeom.mjGEOM_BOX)
        name = "capsule" if kind == int(mujoco.mjtGeom.mjGEOM_CAPSULE) else "box"
        out.append({"link": fk.bodies[fk.geom_body[i]].removeprefix(H.PREFIX), "type": name, "pos": centre,
                    "rot": rot, "size": size})  # fmt: skip
    return out


def point_link_distance(points: np.ndarray, geoms: Sequence[Mapping[str, Any]]) -> np.ndarray:
    """(N, G) distance from each point to each geom's surface (0 inside), vectorised over points."""
    p = np.asarray(points, float)
    out = np.empty((len(p), len(geoms)))
    for j, g in enumerate(geoms):
        q = (p - g["pos"]) @ g["rot"]  # geom frame
        if g["type"] == "capsule":  # segment along z of half-length size[1], radius size[0]
            z = np.clip(q[:, 2], -g["size"][1], g["size"][1])
            d = np.linalg.norm(q - np.stack([np.zeros_like(z), np.zeros_like(z), z], -1), axis=1) - g["size"][0]
        else:
            d = np.linalg.norm(np.maximum(np.abs(q) - g["size"][:3], 0), axis=1)
        out[:, j] = np.maximum(d, 0)
    return out


def contact_points(points: np.ndarray, geoms: Sequence[Mapping[str, Any]], delta: float = 0.01) -> np.ndarray:
    """Per point, the index (into the geoms' distinct links, in order of first appearance) of the nearest link
    within `delta` (Eq. 5.4's delta_i; 1 cm, as in the original authors' implementation), or -1."""
    links = list(dict.fromkeys(g["link"] for g in geoms))
    d = point_link_distance(points, geoms)
    nearest = d.argmin(axis=1)
    link_of = np.array([links.index(g["link"]) for g in geoms])
    return np.where(d[np.arange(len(d)), nearest] < delta, link_of[nearest], -1)


# ----------------------------------------------------------------------------------------------
# Figure 5.3 and MCAP
# ----------------------------------------------------------------------------------------------
def _capsule_lines(g) -> np.ndarray:
    axis = g["rot"][:, 2] * g["size"][1]
    return np.stack([g["pos"] - axis, g["pos"] + axis])


def _box_edges(g) -> list[np.ndarray]:
    s = g["size"][:3]
    c = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * s
    w = g["pos"] + c @ g["rot"].T
    return [w[[a, b]] for a in range(8) for b in range(a + 1, 8) if bin(a ^ b).count("1") == 1]


def figure_demonstrations(demos: pd.DataFrame, views: pd.DataFrame, delta: float = 0.01, max_points: int = 2500):
    """Figure 5.3: per demonstrated grasp the object (its 7 views' clouds, black), the final hand pose (the grip
    placed on the settled object, `settled_grip`; link capsules and boxes in yellow), and the cloud points within
    `delta` of each link -- the points its contact model is learned from -- in a colour per link."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(demos)
    cols = 5
    rows = max(1, math.ceil(n / cols))
    fig = plt.figure(figsize=(3.2 * cols, 3.4 * rows))
    cmap = plt.get_cmap("tab20")
    for k, (_, demo) in enumerate(demos.iterrows()):
        ax = fig.add_subplot(rows, cols, k + 1, projection="3d")
        title = f"{demo['grasp_type_index']} {demo['grasp_type']}"
        if not bool(demo["found"]):
            ax.set_title(title + "\n(not found)", fontsize=8)
            ax.set_axis_off()
            continue
        sub = views[views["grasp_type_index"] == demo["grasp_type_index"]]
        pts = np.concatenate([decode_cloud(v)[0] for _, v in sub.iterrows()]) if len(sub) else np.zeros((0, 3))
        if len(pts) > max_points:
            pts = pts[np.random.default_rng(0).choice(len(pts), max_points, replace=False)]
        pos, quat = settled_grip(demo)
        geoms = link_geoms(pos, quat, demo["grip_joints"])
        near = contact_points(pts, geoms, delta) if len(pts) else np.zeros(0, int)
        ax.scatter(*pts[near < 0].T, s=0.5, c="k", alpha=0.4, depthshade=False)
        links = list(dict.fromkeys(g["link"] for g in geoms))
        for li in np.unique(near[near >= 0]):
            ax.scatter(*pts[near == li].T, s=3, color=cmap(li % 20), depthshade=False, label=links[li])
        for g in geoms:
            if g["link"] == "forearm":
                continue
            if g["type"] == "capsule":
                ax.plot(*_capsule_lines(g).T, color="gold", lw=5 * g["size"][0] / 0.01, alpha=0.8)
            else:
                for e in _box_edges(g):
                    ax.plot(*e.T, color="goldenrod", lw=1)
        centre = np.asarray(demo["object_pos"])
        r = 0.12
        ax.set_xlim(centre[0] - r, centre[0] + r)
        ax.set_ylim(centre[1] - r, centre[1] + r)
        ax.set_zlim(max(centre[2] - 0.02, -0.01), centre[2] + 2 * r - 0.02)
        ax.set_box_aspect((1, 1, 1))
        ax.view_init(elev=25, azim=-60)
        ax.set_title(f"{title}\n{demo['object_id']}", fontsize=8)
        ax.tick_params(labelsize=5)
        if near.max(initial=-1) >= 0:
            ax.legend(fontsize=4, loc="upper left", markerscale=2, handletextpad=0.1)
    fig.suptitle("Training grasps (Figure 5.3): object clouds (black), final hand pose (yellow), contact points per link",
                 fontsize=9)  # fmt: skip
    fig.tight_layout()
    return fig


DEMO_TOPIC_SCHEMA = {
    "title": "pipeline.Demonstration",
    "type": "object",
    "properties": {
        "grasp_type_index": {"type": "integer"},
        "grasp_type": {"type": "string"},
        "object_id": {"type": "string"},
        "scene_id": {"type": "string"},
        "phase": {"type": "string"},
    },
}


def write_mcap(
    path: str | Path,
    demos: pd.DataFrame,
    trajectories: Mapping[int, Mapping[str, Any]],
    views: pd.DataFrame | None = None,
    *,
    rate_hz: float = 20.0,
    gap_s: float = 1.0,
    timing: R.Timing | None = None,
    metadata: Mapping[str, str] | None = None,
) -> int:
    """The demonstrations for Foxglove, one after another on the timeline: `/tf` FrameTransforms world -> wrist,
    world -> every hand link (`hand/<link>`, from the joint angles by forward kinematics), world -> object and
    world -> each view's camera; `/joints` (24 angles); `/demo` (type, object, phase: approach / close / lift /
    hold); `/cloud` (foxglove.PointCloud of the 7 views, in the world frame, at the start of each demonstration);
    `/scene` (foxglove.SceneUpdate: table, object, hand links); clouds and scene as pipeline.sim.scene_mcap writes
    them.
    Needs each found type's trajectory (`Demonstrations.trajectories`).  Returns the number of messages."""
    from pipeline.core.mcap import FRAME_TRANSFORM_SCHEMA, McapLog, foxglove_time, frame_transform
    from pipeline.sim import scene_mcap as SM
    from pipeline.sim.rollout_mcap import JOINTS_SCHEMA

    fk = hand_fk()
    t = 0
    with McapLog(path, metadata=metadata) as log:
        log.channel("/tf", "foxglove.FrameTransform", FRAME_TRANSFORM_SCHEMA)
        log.channel("/joints", "pipeline.JointState", JOINTS_SCHEMA)
        log.channel("/demo", "pipeline.Demonstration", DEMO_TOPIC_SCHEMA)
        log.channel("/cloud", "foxglove.PointCloud", SM.POINT_CLOUD_SCHEMA)
        for _, demo in demos[demos["found"].astype(bool)].iterrows():
            gi = int(demo["grasp_type_index"])
            if gi not in trajectories:
                continue
            tr = trajectories[gi]
            dt = float(tr["timestep"])
            nstep = len(tr["joints"])
            info = {k: demo[k] for k in ("grasp_type", "object_id", "scene_id")} | {"grasp_type_index": gi}
            SM.log_row_scene(log, demo.to_dict(), t, fk.model, fk.geom_ids)  # table, object, hand (/scene)
            if views is not None:
                for _, v in views[views["grasp_type_index"] == gi].iterrows():
                    log.write("/tf", t, frame_transform(t, "world", f"camera_{int(v['view'])}", v["eye"], v["quat"]))
                    log.write("/cloud", t, SM.point_cloud(decode_cloud(v)[0], t))
            steps = phase_steps(timing or R.Timing(), dt)
            bounds = [(0, "approach"), (steps["approach"], "close"), (steps["grip"] + 1, "lift"),
                      (steps["lift_end"] + 1, "hold")]  # fmt: skip
            stride = max(1, int(round(1.0 / (rate_hz * dt))))
            for i in range(0, nstep, stride):
                ts = t + int(i * dt * 1e9)
                for start, phase in bounds:
                    if start <= i < start + stride:
                        log.write("/demo", ts, {**info, "phase": phase})
                wp, wq, joints, op, oq = (np.nan_to_num(np.asarray(tr[k][i], float)) for k in
                                          ("wrist_pos", "wrist_quat", "joints", "object_pos", "object_quat"))  # fmt: skip
                log.write("/tf", ts, frame_transform(ts, "world", "wrist", wp, wq))
                log.write("/tf", ts, frame_transform(ts, "world", "object", op, oq))
                xp, xm = fk(wp[None], wq[None], joints[None])
                for b, name in enumerate(fk.bodies):
                    log.write("/tf", ts, frame_transform(ts, "world", "hand/" + name.removeprefix(H.PREFIX),
                                                         xp[0, b], T.mat_to_quat(xm[0, b])))  # fmt: skip
                log.write("/joints", ts, {"timestamp": foxglove_time(ts), "name": H.JOINTS, "position": joints})
            t += int((nstep * dt + gap_s) * 1e9)
        return log.count
