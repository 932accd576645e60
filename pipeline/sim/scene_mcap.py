"""The scene itself in MCAP, for Foxglove's 3D panel: table, object and hand geometry as `foxglove.SceneUpdate`
entities, the hand's links as `foxglove.FrameTransforms`, a view's cloud as `foxglove.PointCloud` and its depth and
colourised images as `foxglove.RawImage` (docs/trial.md, "Watching a grasp").

Messages are JSON with Foxglove's JSON schemas (the `mcap` writer of `pipeline.core.mcap.McapLog`; no Foxglove
package needed). Geometry comes from the compiled MuJoCo scene (`pipeline.sim.scenes.Scene`), so what a viewer shows
is what the simulator collided: boxes as cubes, spheres, capsules as a cylinder between two spheres, cylinders, and
meshes as their convex hull (MuJoCo collides a mesh geom's hull). Each entity is attached to its body's frame
(`world`, `object`, or `hand/<link>`) with `frame_locked`, so the per-step transforms animate it:
`pipeline.sim.rollout_mcap.log_trajectories` writes /tf (world -> wrist, object) and, through `hand_transforms`, the hand
links; `log_scene` writes the entities at the start of each grasp.

Topics: /scene (SceneUpdate), /hand_tf (FrameTransforms), /reference/cloud (PointCloud), /reference/depth
(RawImage 16UC1, mm), /reference/image (RawImage rgb8: the colourised image of 5.3).
"""

from __future__ import annotations

import base64
from collections.abc import Mapping, Sequence
from typing import Any

import mujoco
import numpy as np

from pipeline.core.mcap import (
    QUATERNION_SCHEMA,
    RAW_IMAGE_SCHEMA,
    TIME_SCHEMA,
    VECTOR3_SCHEMA,
    foxglove_time,
    frame_transform,
)

COLOR_SCHEMA = {"type": "object", "properties": {k: {"type": "number"} for k in "rgba"}}
POSE_SCHEMA = {"type": "object", "properties": {"position": VECTOR3_SCHEMA, "orientation": QUATERNION_SCHEMA}}
_PRIM = {"pose": POSE_SCHEMA, "size": VECTOR3_SCHEMA, "color": COLOR_SCHEMA}
#: Foxglove's `foxglove.SceneUpdate` (the parts this module writes).
SCENE_UPDATE_SCHEMA = {
    "title": "foxglove.SceneUpdate",
    "type": "object",
    "properties": {
        "deletions": {"type": "array", "items": {"type": "object"}},
        "entities": {
            "type": "array",
            "items": {
                "type": "object",
                "properties": {
                    "timestamp": TIME_SCHEMA,
                    "frame_id": {"type": "string"},
                    "id": {"type": "string"},
                    "lifetime": TIME_SCHEMA,
                    "frame_locked": {"type": "boolean"},
                    "metadata": {"type": "array", "items": {"type": "object"}},
                    "cubes": {"type": "array", "items": {"type": "object", "properties": _PRIM}},
                    "spheres": {"type": "array", "items": {"type": "object", "properties": _PRIM}},
                    "cylinders": {
                        "type": "array",
                        "items": {
                            "type": "object",
                            "properties": {
                                **_PRIM,
                                "bottom_scale": {"type": "number"},
                                "top_scale": {"type": "number"},
                            },
                        },
                    },
                    "triangles": {
                        "type": "array",
                        "items": {
                            "type": "object",
                            "properties": {
                                "pose": POSE_SCHEMA,
                                "points": {"type": "array", "items": VECTOR3_SCHEMA},
                                "color": COLOR_SCHEMA,
                                "indices": {"type": "array", "items": {"type": "integer"}},
                            },
                        },
                    },
                },
            },
        },
    },
}
#: Foxglove's `foxglove.FrameTransforms`: many transforms in one message.
FRAME_TRANSFORMS_SCHEMA = {
    "title": "foxglove.FrameTransforms",
    "type": "object",
    "properties": {"transforms": {"type": "array", "items": {"type": "object"}}},
}
#: Foxglove's `foxglove.PointCloud` (data base64-encoded; field type 7 = FLOAT32).
POINT_CLOUD_SCHEMA = {
    "title": "foxglove.PointCloud",
    "type": "object",
    "properties": {
        "timestamp": TIME_SCHEMA,
        "frame_id": {"type": "string"},
        "pose": POSE_SCHEMA,
        "point_stride": {"type": "integer"},
        "fields": {"type": "array", "items": {"type": "object"}},
        "data": {"type": "string", "contentEncoding": "base64"},
    },
}
FLOAT32 = 7

COLOURS = {"table": (0.6, 0.5, 0.4, 1.0), "object": (0.2, 0.5, 0.9, 1.0), "hand": (0.85, 0.75, 0.65, 0.9),
           "support": (0.7, 0.7, 0.7, 0.6)}  # fmt: skip


def _vec(v: Sequence[float]) -> dict[str, float]:
    return {"x": round(float(v[0]), 5), "y": round(float(v[1]), 5), "z": round(float(v[2]), 5)}


def _pose(pos: Sequence[float], quat_wxyz: Sequence[float]) -> dict[str, Any]:
    q = np.asarray(quat_wxyz, float)
    return {"position": _vec(pos), "orientation": {"x": q[1], "y": q[2], "z": q[3], "w": q[0]}}


def _colour(c: Sequence[float]) -> dict[str, float]:
    return dict(zip("rgba", map(float, c)))


def _hull(verts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and triangle indices of a point set's convex hull (what MuJoCo collides for a mesh geom)."""
    from scipy.spatial import ConvexHull, QhullError

    try:
        h = ConvexHull(verts)
    except (QhullError, ValueError):  # flat or degenerate: no triangles
        return verts[:0], np.zeros((0, 3), int)
    used = np.unique(h.simplices)
    remap = np.full(len(verts), -1)
    remap[used] = np.arange(len(used))
    return verts[used], remap[h.simplices]


def geom_primitives(
    model: mujoco.MjModel, geoms: Sequence[int], colour: Sequence[float], data: mujoco.MjData | None = None
) -> dict[str, list]:
    """Foxglove primitives of MuJoCo geoms, posed in their body's frame (geom_pos, geom_quat), or in the world when
    `data` (after mj_kinematics) is given."""
    out: dict[str, list] = {"cubes": [], "spheres": [], "cylinders": [], "triangles": []}
    col = _colour(colour)
    T = mujoco.mjtGeom
    for g in geoms:
        g = int(g)
        t, size = int(model.geom_type[g]), model.geom_size[g]
        pos, quat = model.geom_pos[g], model.geom_quat[g]
        if data is not None:
            pos, quat = data.geom_xpos[g].copy(), np.empty(4)
            mujoco.mju_mat2Quat(quat, data.geom_xmat[g])
        if t == T.mjGEOM_BOX:
            out["cubes"].append({"pose": _pose(pos, quat), "size": _vec(2 * size), "color": col})
        elif t == T.mjGEOM_SPHERE:
            out["spheres"].append({"pose": _pose(pos, quat), "size": _vec([2 * size[0]] * 3), "color": col})
        elif t in (T.mjGEOM_CAPSULE, T.mjGEOM_CYLINDER):
            r, h = float(size[0]), float(size[1])
            out["cylinders"].append({"pose": _pose(pos, quat), "size": _vec([2 * r, 2 * r, 2 * h]), "bottom_scale": 1.0,
                                     "top_scale": 1.0, "color": col})  # fmt: skip
            if t == T.mjGEOM_CAPSULE:  # the two caps, along the geom's z axis
                axis = np.zeros(3)
                mujoco.mju_rotVecQuat(axis, np.array([0.0, 0.0, h]), quat)
                for s in (1, -1):
                    out["spheres"].append(
                        {"pose": _pose(pos + s * axis, quat), "size": _vec([2 * r] * 3), "color": col}
                    )
        elif t == T.mjGEOM_MESH:
            mid = int(model.geom_dataid[g])
            a, n = int(model.mesh_vertadr[mid]), int(model.mesh_vertnum[mid])
            verts, tri = _hull(np.asarray(model.mesh_vert[a : a + n], float))
            if len(tri):
                out["triangles"].append({"pose": _pose(pos, quat), "points": [_vec(v) for v in verts],
                                         "indices": tri.ravel().tolist(), "color": col})  # fmt: skip
    return {k: v for k, v in out.items() if v}


def entity(t_ns: int, frame_id: str, eid: str, primitives: Mapping[str, list], **meta: Any) -> dict[str, Any]:
    return {
        "timestamp": foxglove_time(t_ns),
        "frame_id": frame_id,
        "id": eid,
        "lifetime": {"sec": 0, "nsec": 0},  # until replaced
        "frame_locked": True,
        "metadata": [{"key": str(k), "value": str(v)} for k, v in meta.items()],
        **primitives,
    }


def hand_frame(body_name: str) -> str:
    """The frame of a hand link, `hand/<link>` (as the demonstrations' MCAP names them)."""
    return "hand/" + body_name.removeprefix("robot0:")


def hand_entities(model: mujoco.MjModel, geoms: Sequence[int], t_ns: int) -> list[dict[str, Any]]:
    """One entity per hand link carrying collision geoms, on the link's frame `hand/<link>`."""
    out = []
    for b in hand_bodies(model, geoms):
        gs = [g for g in geoms if model.geom_bodyid[g] == b]
        name = hand_frame(model.body(b).name)
        out.append(entity(t_ns, name, name, geom_primitives(model, gs, COLOURS["hand"])))
    return out


def hand_bodies(model: mujoco.MjModel, hand_geoms: Sequence[int]) -> list[int]:
    """The bodies that carry the hand's collision geoms (each an entity on its own frame)."""
    return sorted({int(model.geom_bodyid[g]) for g in hand_geoms})


def scene_update(scene: Any, t_ns: int, **meta: Any) -> dict[str, Any]:
    """SceneUpdate of a `pipeline.sim.scenes.Scene`: the table and any static support (world frame), the object (its
    body frame `object`) and, when the scene has the hand, every hand link (frame `hand/<link>`)."""
    m = scene.model
    hand = set(map(int, scene.hand_geoms))
    ents = [entity(t_ns, "world", "table", geom_primitives(m, [scene.table_geom], COLOURS["table"]), **meta)]
    # Static supports (the cup of `in_water_cup`): geoms of neither the table, the floor, the object nor the hand,
    # posed in the world at qpos0 (they never move).
    support = [g for g in range(m.ngeom) if g not in (scene.table_geom, scene.floor_geom) and g not in hand
               and m.geom_bodyid[g] != scene.object_body and m.geom_group[g] < 3 and m.geom_contype[g] > 0
               and m.body_mocapid[m.geom_bodyid[g]] < 0]  # fmt: skip
    if support:
        d = mujoco.MjData(m)
        mujoco.mj_kinematics(m, d)
        ents.append(entity(t_ns, "world", "support", geom_primitives(m, support, COLOURS["support"], d)))
    obj_geoms = [g for g in range(m.ngeom) if m.geom_bodyid[g] == scene.object_body and m.geom_group[g] < 3]
    ents.append(entity(t_ns, "object", "object", geom_primitives(m, obj_geoms, COLOURS["object"]), **meta))
    if len(scene.hand_geoms):
        ents += hand_entities(m, [int(g) for g in scene.hand_geoms], t_ns)
    return {"deletions": [], "entities": ents}


class HandFrames:
    """World poses of the hand's links from a rollout state's qpos (mj_kinematics on a scratch MjData)."""

    def __init__(self, scene: Any):
        self.model = scene.model
        self.data = mujoco.MjData(self.model)
        self.bodies = hand_bodies(self.model, scene.hand_geoms) if len(scene.hand_geoms) else []
        self.names = [hand_frame(self.model.body(b).name) for b in self.bodies]

    def message(self, qpos: np.ndarray, t_ns: int) -> dict[str, Any]:
        self.data.qpos[:] = qpos
        mujoco.mj_kinematics(self.model, self.data)
        return {
            "transforms": [
                frame_transform(t_ns, "world", n, self.data.xpos[b], self.data.xquat[b])
                for b, n in zip(self.bodies, self.names)
            ]
        }


def register(log: Any) -> None:
    """The scene channels on an open `McapLog` (idempotent)."""
    log.channel("/scene", "foxglove.SceneUpdate", SCENE_UPDATE_SCHEMA)
    log.channel("/hand_tf", "foxglove.FrameTransforms", FRAME_TRANSFORMS_SCHEMA)


def log_scene(log: Any, scene: Any, t_ns: int, **meta: Any) -> None:
    """Write the scene's entities at `t_ns` (the start of a grasp: entities with the same id replace the last)."""
    register(log)
    log.write("/scene", t_ns, scene_update(scene, t_ns, **meta))


def point_cloud(points: np.ndarray, t_ns: int, frame_id: str = "world") -> dict[str, Any]:
    """A PointCloud message of (n, 3) points (float32 x, y, z): the pipeline's one point-cloud writer (every view
    cloud logged to MCAP, with `POINT_CLOUD_SCHEMA`)."""
    pts = np.ascontiguousarray(points, np.float32).reshape(-1, 3)
    return {
        "timestamp": foxglove_time(t_ns),
        "frame_id": frame_id,
        "pose": _pose([0, 0, 0], [1, 0, 0, 0]),
        "point_stride": 12,
        "fields": [{"name": k, "offset": 4 * i, "type": FLOAT32} for i, k in enumerate("xyz")],
        "data": base64.b64encode(pts.tobytes()).decode(),
    }


def raw_image(image: np.ndarray, t_ns: int, frame_id: str = "camera") -> dict[str, Any]:
    """A RawImage of an (H, W) depth map in metres (-> 16UC1 millimetres) or an (H, W, 3) uint8 image (rgb8)."""
    img = np.asarray(image)
    if img.ndim == 2:
        data = np.clip(np.nan_to_num(img) * 1000.0, 0, 65535).astype("<u2")
        enc, step = "16UC1", 2 * img.shape[1]
    else:
        data, enc, step = np.ascontiguousarray(img, np.uint8), "rgb8", 3 * img.shape[1]
    return {
        "timestamp": foxglove_time(t_ns),
        "frame_id": frame_id,
        "width": int(img.shape[1]),
        "height": int(img.shape[0]),
        "encoding": enc,
        "step": int(step),
        "data": base64.b64encode(np.ascontiguousarray(data).tobytes()).decode(),
    }


def log_view(
    log: Any,
    t_ns: int,
    points: np.ndarray | None = None,
    depth: np.ndarray | None = None,
    image: np.ndarray | None = None,
    eye: Sequence[float] | None = None,
    quat: Sequence[float] | None = None,
    prefix: str = "/reference",
) -> None:
    """A view's cloud (world frame), depth and colourised image, and the camera frame (world -> camera; MuJoCo's
    camera convention: looking along -z, y up)."""
    if eye is not None and quat is not None:
        from pipeline.core.mcap import FRAME_TRANSFORM_SCHEMA

        log.channel("/tf", "foxglove.FrameTransform", FRAME_TRANSFORM_SCHEMA)
        log.write("/tf", t_ns, frame_transform(t_ns, "world", "camera", eye, quat))
    if points is not None:
        log.channel(f"{prefix}/cloud", "foxglove.PointCloud", POINT_CLOUD_SCHEMA)
        log.write(f"{prefix}/cloud", t_ns, point_cloud(points, t_ns))
    for topic, img in (("depth", depth), ("image", image)):
        if img is not None:
            log.channel(f"{prefix}/{topic}", "foxglove.RawImage", RAW_IMAGE_SCHEMA)
            log.write(f"{prefix}/{topic}", t_ns, raw_image(img, t_ns))


def log_row_scene(
    log: Any,
    row: Mapping[str, Any],
    t_ns: int,
    hand_model: mujoco.MjModel | None = None,
    hand_geoms: Sequence[int] = (),
    root: str = ".",
) -> None:
    """The entities of a scene row (table, support, object; built without the hand) and, from a separate hand model
    (the demonstrations' `HandFK.model`), the hand links: for writers that hold a row rather than a `Scene`."""
    from pipeline.sim.catalog import object_source
    from pipeline.sim.scenes import build_scene

    register(log)
    scene = build_scene(row, object_source(row, root), with_hand=False)
    msg = scene_update(scene, t_ns, scene_id=row.get("scene_id", ""))
    if hand_model is not None and len(hand_geoms):
        msg["entities"] += hand_entities(hand_model, [int(g) for g in hand_geoms], t_ns)
    log.write("/scene", t_ns, msg)
