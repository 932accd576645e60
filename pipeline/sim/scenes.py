"""Grasping scenes as MuJoCo state (thesis Section 5.3.3 steps 1 and 4; Section 5.4; Table 5.1; Figure 5.8).

A scene is one object on a table, described by one row of SCENE_SCHEMA: the object, its placement, scale, weight,
friction, its cameras and its settled pose.  `pipeline.sim.scene_sampling` draws the rows of random scenes
(`sample_scenes`); this module turns a row into the MuJoCo state it describes, so a row always rebuilds that state.

`build_scene` composes the MuJoCo model with MjSpec: table, a floor under it (a physics-only catch plane for knocked-off
objects, not seen by the depth sensor), optional cup, the object's own spec attached (its standalone `model.xml` from
the objects stage, or a primitive of `primitive_object_xml` in tests) and optionally the hand (`pipeline.sim.hand`).
World frame: origin at the centre of the table top, z up.

The state every later stage uses is the *settled* one: `settle` drops the object from its sampled placement onto its
support (table, or the cup's bottom) until it is at rest, once, in the sample_scenes stage, and the scenes table
stores the resting pose (`settled_pos`, `settled_quat`, the body frame of the object's free joint in the world) with
the cup's position.  `build_scene(row)` + `settled_qpos(scene)` rebuild that exact state from a row: the depth views,
the candidate grasps and every rollout see the same object pose.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import pyarrow as pa

from pipeline.core.transforms import yaw_quat
from pipeline.objects.classes import WEIGHT_RANGES_G
from pipeline.objects.decompose import object_spec
from pipeline.sim import hand as H
from pipeline.sim.sensors import add_sensors

TABLE_HALF = (0.5, 0.5, 0.025)
#: A floor 75 cm below the table top (a table's height) catches objects knocked off the table, so they stop there
#: instead of falling for ever (the executor calls such a grasp `dropped`).  Geom group 3: the depth sensor's
#: geomgroup (groups 0-2) does not see it, so it changes no rendered view.
FLOOR_Z = -0.75
FLOOR_GROUP = 3
CUP_INNER_RADIUS = 0.035
CUP_HEIGHT = 0.09
CUP_WALL = 0.004


SCENE_SCHEMA = pa.schema(
    [
        ("scene_id", pa.string()),
        ("split", pa.string()),
        ("shard", pa.int32()),
        ("index", pa.int32()),
        ("object_id", pa.string()),
        ("class_name", pa.string()),
        ("model_path", pa.string()),
        ("placement", pa.string()),
        ("scale", pa.float64()),
        ("mass_kg", pa.float64()),
        ("friction", pa.float64()),
        ("pos_x", pa.float64()),
        ("pos_y", pa.float64()),
        ("quat", pa.list_(pa.float64(), 4)),  # sampled orientation (w, x, y, z) of the placement, before settling
        # the settled state (`settle`): what the views show and the grasps start from
        ("settled_pos", pa.list_(pa.float64(), 3)),  # object body frame in the world at rest, m
        ("settled_quat", pa.list_(pa.float64(), 4)),  # its orientation (w, x, y, z)
        ("cup_pos", pa.list_(pa.float64(), 3)),  # the static cup of `in_water_cup` (null without one)
        ("settled_after_s", pa.float64()),  # simulated time until at rest
        ("settled_speed", pa.float64()),  # object speed when settling stopped, m/s (linear; rad/s x 0.1 m angular)
        ("at_rest", pa.bool_()),  # at rest before the time limit (False: the pose after Settle.max_s)
        ("cam_azimuth", pa.list_(pa.float64())),  # rad, one per view
        ("cam_elevation", pa.list_(pa.float64())),  # rad
        ("cam_distance", pa.list_(pa.float64())),  # m from the table centre
        ("cam_target", pa.list_(pa.list_(pa.float64(), 3))),  # the look-at point, m
        ("reference_view", pa.int32()),
        ("seed", pa.int64()),
    ]
)


def camera_eye(azimuth, elevation, distance) -> np.ndarray:
    """Camera position(s), distance measured from the table centre (5.3.3 step 2)."""
    az, el, d = (np.asarray(x, float) for x in (azimuth, elevation, distance))
    return np.stack([d * np.cos(el) * np.cos(az), d * np.cos(el) * np.sin(az), d * np.sin(el)], axis=-1)


def weight_range_g(row: Mapping[str, Any]) -> tuple[float, float]:
    """A catalogue row's weight range in grams; Table 5.1's class range when the catalogue lacks the columns."""
    lo, hi = row.get("weight_min_g"), row.get("weight_max_g")
    if lo is None or hi is None or (isinstance(lo, float) and math.isnan(lo)):
        return WEIGHT_RANGES_G.get(str(row["class_name"]), (50, 500))
    return float(lo), float(hi)


# ----------------------------------------------------------------------------------------------
# Objects: the objects stage's model.xml, or primitives for tests
# ----------------------------------------------------------------------------------------------
def primitive_object_xml(kind: str, size: tuple[float, ...], mass: float = 0.3, name: str = "prim") -> str:
    """A standalone MJCF in the objects stage's contract (docs/objects.md): body `object`, freejoint `object_free`,
    frame at the base centre.  kind 'can' (radius, half-height), 'box' (half extents x, y, z) or 'sphere' (radius)."""
    if kind == "can":
        r, hh = size
        geom = f'<geom name="object_part_000" type="cylinder" size="{r} {hh}" pos="0 0 {hh}" mass="{mass}"/>'
    elif kind == "box":
        hx, hy, hz = size
        geom = f'<geom name="object_part_000" type="box" size="{hx} {hy} {hz}" pos="0 0 {hz}" mass="{mass}"/>'
    elif kind == "sphere":
        (r,) = size
        geom = f'<geom name="object_part_000" type="sphere" size="{r}" pos="0 0 {r}" mass="{mass}"/>'
    else:
        raise ValueError(f"unknown primitive {kind!r}")
    geom = geom.replace("/>", ' condim="4" friction="0.75 0.005 0.0001"/>')
    return (
        f'<mujoco model="{name}"><worldbody><body name="object"><freejoint name="object_free"/>'
        f"{geom}</body></worldbody></mujoco>"
    )


def load_object_spec(source: str | Path) -> mujoco.MjSpec:
    """An object's MjSpec from a model.xml path or an MJCF string, with absolute mesh paths (safe to attach)."""
    text = str(source)
    if text.lstrip().startswith("<"):
        return mujoco.MjSpec.from_string(text)
    return object_spec(Path(text).resolve())  # the objects stage's own loader (the model.xml contract)


def _scale_object(spec: mujoco.MjSpec, s: float) -> None:
    """Scale the object's geometry by s about its frame origin (mesh scale, primitive sizes, positions)."""
    for mesh in spec.meshes:
        mesh.scale = np.asarray(mesh.scale) * s
    for geom in spec.geoms:
        geom.pos = np.asarray(geom.pos) * s
        if int(geom.type) != int(mujoco.mjtGeom.mjGEOM_MESH):
            geom.size = np.asarray(geom.size) * s
    for body in spec.bodies:
        if body.name != "object":
            body.pos = np.asarray(body.pos) * s
    for site in spec.sites:
        site.pos = np.asarray(site.pos) * s


@dataclass
class Scene:
    """A compiled scene: model, the ids the executor and the camera need, the row it was built from and the object
    source (so `settled_qpos` can settle a row that carries no settled pose)."""

    model: mujoco.MjModel
    object_body: int
    object_qpos: int  # qpos address of the object's free joint
    object_geoms: np.ndarray
    table_geom: int
    hand: bool
    row: dict = field(default_factory=dict)
    hand_geoms: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    source: str | Path | None = None
    floor_geom: int = -1


def build_scene(
    row: Mapping[str, Any],
    source: str | Path | None = None,
    *,
    with_hand: bool = True,
    physics: Mapping[str, Any] | None = None,
    hand_settings: H.HandSettings | None = None,
    offscreen: tuple[int, int] = (640, 480),
    camera_fovy: float = 45.0,
) -> Scene:
    """Compose table + (cup) + object (+ hand) for a scene row; mass and friction set per scene (Section 5.4)."""
    physics = dict(physics or {})
    spec = H.hand_spec(hand_settings or H.HandSettings()) if with_hand else mujoco.MjSpec()
    H.set_physics(
        spec, **{k: physics[k] for k in ("timestep", "impratio", "noslip_iterations", "iterations") if k in physics}
    )
    spec.visual.global_.offwidth = max(offscreen[0], 640)
    spec.visual.global_.offheight = max(offscreen[1], 480)
    # Depth sensor: no multisampling (each pixel sampled at its centre, as the ray-cast path does; the software
    # renderer runs ~3x faster) and fine tessellation of primitives (spheres and cylinders are rendered as polygons:
    # 128 x 64 puts them within 0.1 mm of the exact surface the rays hit).  Meshes are rendered as they are.
    spec.visual.quality.offsamples = 0
    spec.visual.quality.numslices = 128
    spec.visual.quality.numstacks = 64
    spec.visual.map.znear = 0.01
    spec.visual.map.zfar = 50.0
    spec.stat.extent = 1.0
    spec.stat.center = [0, 0, 0]
    spec.worldbody.add_light(
        name="top",
        pos=[0, 0, 3],
        dir=[0, 0, -1],
        type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
        diffuse=[0.7, 0.7, 0.7],
        ambient=[0.3, 0.3, 0.3],
    )
    table = spec.worldbody.add_geom(
        name="table",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=list(TABLE_HALF),
        pos=[0, 0, -TABLE_HALF[2]],
        rgba=[0.6, 0.5, 0.4, 1],
        friction=[0.5, 0.005, 0.0001],
    )
    del table
    spec.worldbody.add_geom(
        name="floor",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[0, 0, 1],
        pos=[0, 0, FLOOR_Z],
        group=FLOOR_GROUP,
        friction=[1.0, 0.005, 0.0001],
    )
    spec.worldbody.add_camera(name="depth_camera", pos=[0, 0, 1], fovy=camera_fovy)  # moved per view (camera.py)
    source = source if source is not None else row["model_path"]
    obj_spec = load_object_spec(source)
    _scale_object(obj_spec, float(row.get("scale", 1.0)))
    base_z = 0.0
    if row.get("placement") == "in_water_cup":
        cup = _present(row.get("cup_pos"))
        cx, cy = (float(cup[0]), float(cup[1])) if cup is not None else (float(row["pos_x"]), float(row["pos_y"]))
        base_z = _add_cup(spec, cx, cy)
    frame = spec.worldbody.add_frame(
        pos=[float(row["pos_x"]), float(row["pos_y"]), base_z],
        quat=list(np.asarray(row.get("quat", [1, 0, 0, 0]), float)),
    )
    frame.attach_body(obj_spec.body("object"), "obj/", "")
    if with_hand:
        add_sensors(spec)
    model = spec.compile()
    obj = model.body("obj/object").id
    geoms = np.flatnonzero(model.geom_bodyid == obj)
    geoms = geoms[model.geom_contype[geoms] > 0]
    # Mass: scale body mass and inertia to the sampled weight (inertia is linear in mass at fixed geometry).
    if "mass_kg" in row and row["mass_kg"]:
        ratio = float(row["mass_kg"]) / float(model.body_mass[obj])
        model.body_mass[obj] *= ratio
        model.body_inertia[obj] *= ratio
    if "friction" in row and row["friction"]:
        model.geom_friction[geoms, 0] = float(row["friction"])
    jnt = model.joint("obj/object_free").id
    hand_geoms = np.zeros(0, int)
    if with_hand:
        fk_root = model.body(H.ROOT_BODY).id
        hand_bodies = [b for b in range(model.nbody) if b == fk_root or H.is_descendant(model, b, fk_root)]
        hand_geoms = np.flatnonzero(np.isin(model.geom_bodyid, hand_bodies) & (model.geom_contype > 0))
    data = mujoco.MjData(model)
    mujoco.mj_setConst(model, data)
    sc = Scene(
        model=model,
        object_body=obj,
        object_qpos=int(model.jnt_qposadr[jnt]),
        object_geoms=geoms,
        table_geom=model.geom("table").id,
        hand=with_hand,
        row=dict(row),
        hand_geoms=hand_geoms,
        source=source,
        floor_geom=model.geom("floor").id,
    )
    _rest_on_support(sc, base_z)
    return sc


def _present(value: Any) -> np.ndarray | None:
    """A stored list column as an array, or None where the row has none (missing, None, NaN)."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return None
    arr = np.asarray(value, float)
    return None if arr.size == 0 or not np.isfinite(arr).all() else arr


def _add_cup(spec: mujoco.MjSpec, x: float, y: float, n: int = 16) -> float:
    """A static cup (Section 5.4: utensils stand in a cup of water) at (x, y); returns the height of its bottom."""
    cup = spec.worldbody.add_body(name="cup", pos=[x, y, 0])
    bottom = 0.006
    cup.add_geom(
        name="cup_bottom",
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[CUP_INNER_RADIUS + CUP_WALL, bottom / 2, 0],
        pos=[0, 0, bottom / 2],
        rgba=[0.8, 0.8, 0.9, 1],
    )
    r = CUP_INNER_RADIUS + CUP_WALL / 2
    half_w = r * math.tan(math.pi / n) * 1.05
    for k in range(n):
        a = 2 * math.pi * k / n
        cup.add_geom(
            name=f"cup_wall_{k:02d}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[CUP_WALL / 2, half_w, CUP_HEIGHT / 2],
            pos=[r * math.cos(a), r * math.sin(a), CUP_HEIGHT / 2],
            quat=list(yaw_quat(a)),
            rgba=[0.8, 0.8, 0.9, 1],
        )
    return bottom


def _rest_on_support(sc: Scene, base_z: float) -> None:
    """Lift the object so its lowest point sits on the table (or the cup's bottom) in the model's qpos0."""
    m = sc.model
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    low = np.inf
    for g in sc.object_geoms:
        low = min(low, geom_lowest_z(m, d, int(g)))
    m.qpos0[sc.object_qpos + 2] += base_z - low + 1e-4


def geom_lowest_z(m: mujoco.MjModel, d: mujoco.MjData, g: int) -> float:
    """Lowest world z of geom g (mesh, sphere, box, cylinder or capsule; else its bounding sphere) after kinematics."""
    pos, mat = d.geom_xpos[g], d.geom_xmat[g].reshape(3, 3)
    t = int(m.geom_type[g])
    G = mujoco.mjtGeom
    size = m.geom_size[g]
    if t == int(G.mjGEOM_MESH):
        mid = m.geom_dataid[g]
        a, n = m.mesh_vertadr[mid], m.mesh_vertnum[mid]
        verts = m.mesh_vert[a : a + n] @ mat.T + pos
        return float(verts[:, 2].min())
    if t == int(G.mjGEOM_SPHERE):
        return float(pos[2] - size[0])
    if t == int(G.mjGEOM_BOX):
        return float(pos[2] - np.abs(mat[2]) @ size)
    if t in (int(G.mjGEOM_CYLINDER), int(G.mjGEOM_CAPSULE)):
        axis = mat[:, 2]
        radial = size[0] * math.sqrt(max(0.0, 1 - axis[2] ** 2))
        cap = size[0] * abs(axis[2]) if t == int(G.mjGEOM_CAPSULE) else 0.0
        return float(pos[2] - abs(axis[2]) * size[1] - radial - cap)
    return float(pos[2] - m.geom_rbound[g])


@dataclass(frozen=True)
class Settle:
    """When a dropped object counts as at rest (config `sim.settle`): simulated for at least `min_s`, then until its
    speed stays below `speed` (m/s; angular speed counts as the speed of a point 10 cm from the axis) for `still_s`,
    at most `max_s`.  Randomly placed mugs and cups move centimetres and turn tens of degrees before they rest."""

    min_s: float = 0.3
    max_s: float = 3.0
    speed: float = 0.002
    still_s: float = 0.2

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any]) -> Settle:
        return cls(**{k: float(v) for k, v in cfg.items() if k in cls.__dataclass_fields__})


def settle(sc: Scene, settings: Settle = Settle()) -> dict[str, Any]:
    """Drop the object from its placement (the model's qpos0) onto its support and let it come to rest, without the
    hand (a scene built `with_hand=False`; the hand is never near the object before a grasp).  Returns the
    settled-state columns of SCENE_SCHEMA."""
    m = sc.model
    if sc.hand:
        raise ValueError("settle a scene built without the hand (build_scene(..., with_hand=False))")
    d = mujoco.MjData(m)
    jnt = m.body_jntadr[sc.object_body]
    dof = int(m.jnt_dofadr[jnt])
    dt = m.opt.timestep
    n_min, n_max = int(round(settings.min_s / dt)), int(round(settings.max_s / dt))
    need_still = max(1, int(round(settings.still_s / dt)))
    still, speed, steps = 0, math.inf, 0
    while steps < n_max:
        mujoco.mj_step(m, d)
        steps += 1
        v = d.qvel[dof : dof + 6]
        speed = float(max(np.linalg.norm(v[:3]), 0.1 * np.linalg.norm(v[3:])))
        still = still + 1 if speed < settings.speed else 0
        if steps >= n_min and still >= need_still:
            break
    q = d.qpos[sc.object_qpos : sc.object_qpos + 7].copy()
    q[3:] /= np.linalg.norm(q[3:])
    cup = None
    if sc.row.get("placement") == "in_water_cup":
        cup = m.body("cup").pos.tolist()
    return {
        "settled_pos": q[:3].tolist(),
        "settled_quat": q[3:].tolist(),
        "cup_pos": cup,
        "settled_after_s": steps * dt,
        "settled_speed": speed,
        "at_rest": bool(still >= need_still),
    }


def settle_row(
    row: Mapping[str, Any],
    source: str | Path | None = None,
    physics: Mapping[str, Any] | None = None,
    settings: Settle = Settle(),
) -> dict[str, Any]:
    """The row with its settled-state columns filled (a hand-free scene is built and settled)."""
    sc = build_scene(row, source, with_hand=False, physics=physics)
    return {**dict(row), **settle(sc, settings)}


def physics_of(m: mujoco.MjModel) -> dict[str, Any]:
    """The solver settings of a compiled scene, as `build_scene(physics=...)` takes them."""
    o = m.opt
    return {"timestep": o.timestep, "impratio": o.impratio, "noslip_iterations": int(o.noslip_iterations),
            "iterations": int(o.iterations)}  # fmt: skip


def settled_qpos(sc: Scene) -> np.ndarray:
    """The model's qpos with the object at the row's settled pose: the state views are rendered in and grasps start
    from.  A row without one (hand-written rows of tests and benchmarks) is settled here first, with the same
    physics and default `Settle`, and the pose kept in `sc.row`."""
    pos, quat = _present(sc.row.get("settled_pos")), _present(sc.row.get("settled_quat"))
    if pos is None or quat is None:
        sc.row.update(settle_row(sc.row, sc.source, physics_of(sc.model)))
        pos, quat = np.asarray(sc.row["settled_pos"]), np.asarray(sc.row["settled_quat"])
    qpos = sc.model.qpos0.copy()
    qpos[sc.object_qpos : sc.object_qpos + 3] = pos
    qpos[sc.object_qpos + 3 : sc.object_qpos + 7] = quat
    return qpos


def initial_state(
    sc: Scene,
    settle_s: float | None = None,
    hand_pose: tuple[np.ndarray, np.ndarray] | None = None,
    ctrl: np.ndarray | None = None,
) -> np.ndarray:
    """The scene's initial state (mjSTATE_FULLPHYSICS): the object at rest in its settled pose (`settled_qpos`: the
    row's, the pose its views show), the hand parked out of reach or put at `hand_pose` with the mocap on it,
    velocities zero, time 0.  `settle_s` (the minimum settling time) applies only where the row has no settled pose
    yet and this call settles it."""
    m = sc.model
    if settle_s is not None and _present(sc.row.get("settled_pos")) is None:
        sc.row.update(settle_row(sc.row, sc.source, physics_of(m), Settle(min_s=float(settle_s))))
    d = mujoco.MjData(m)
    d.qpos[:] = settled_qpos(sc)
    if sc.hand:
        pose = hand_pose if hand_pose is not None else (np.array([0.0, 0.0, 2.0]), np.array([1.0, 0, 0, 0]))
        _place_hand(m, d, pose[0], pose[1], ctrl)
    d.qvel[:] = 0
    d.time = 0.0
    mujoco.mj_forward(m, d)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.empty(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, d, state, spec)
    return state


def _place_hand(m: mujoco.MjModel, d: mujoco.MjData, pos, quat, ctrl=None) -> None:
    adr = int(m.jnt_qposadr[m.joint(H.ROOT_JOINT).id])
    d.qpos[adr : adr + 3] = pos
    d.qpos[adr + 3 : adr + 7] = quat
    joints = H.ctrl_to_joints(H.OPEN if ctrl is None else ctrl)
    for i, j in enumerate(H.JOINTS):
        d.qpos[m.jnt_qposadr[m.joint(H.PREFIX + j).id]] = joints[i]
    d.mocap_pos[0] = pos
    d.mocap_quat[0] = quat
    d.ctrl[:] = H.OPEN if ctrl is None else ctrl
    mujoco.mj_forward(m, d)
