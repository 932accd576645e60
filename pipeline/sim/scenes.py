"""Randomised grasping scenes (thesis Section 5.3.3 steps 1, 2 and 4; Section 5.4; Table 5.1; Figure 5.8).

A scene is one object on a table.  `sample_scenes` draws, per scene: an object of the catalogue; its placement by the
object's rule (`upright_turn`: upright with a uniform turn about gravity; `random`: any orientation, for mugs and
cups; `in_water_cup`: standing in a cup, for utensils); a position uniform in the 10 x 10 cm square at the table's
centre; a scale factor in [0.9, 1.1]; a weight uniform in the class's Table 5.1 range; a friction coefficient uniform
in [0.5, 1]; and 20 camera poses (elevation 30-57 deg, azimuth 0-2pi, distance 45-75 cm from the table centre,
looking at a random point of the square), one of them the reference view that feeds the generative model.  The fixed
'robot' camera (the red point of Figure 5.8) is `robot_camera`.

`build_scene` composes the MuJoCo model with MjSpec: table, optional cup, the object's own spec attached (its
standalone `model.xml` from the objects stage, or a primitive of `primitive_object_xml` in tests) and optionally the
hand (`pipeline.sim.hand`).  World frame: origin at the centre of the table top, z up.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import pandas as pd
import pyarrow as pa

from pipeline.core.transforms import random_quat, yaw_quat
from pipeline.objects.classes import WEIGHT_RANGES_G
from pipeline.objects.decompose import object_spec
from pipeline.sim import hand as H
from pipeline.sim.sensors import add_sensors

PLACEMENTS = ("upright_turn", "random", "in_water_cup")
TABLE_HALF = (0.5, 0.5, 0.025)
CUP_INNER_RADIUS = 0.035
CUP_HEIGHT = 0.09
CUP_WALL = 0.004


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
        ("quat", pa.list_(pa.float64(), 4)),  # object orientation (w, x, y, z) before settling
        ("cam_azimuth", pa.list_(pa.float64())),  # rad, one per view
        ("cam_elevation", pa.list_(pa.float64())),  # rad
        ("cam_distance", pa.list_(pa.float64())),  # m from the table centre
        ("cam_target", pa.list_(pa.list_(pa.float64(), 3))),  # the look-at point, m
        ("reference_view", pa.int32()),
        ("seed", pa.int64()),
    ]
)


def sample_cameras(rng: np.random.Generator, n: int, ranges: SceneRanges = SceneRanges()) -> dict[str, np.ndarray]:
    """n camera poses of Section 5.3.3 step 2: elevation, azimuth, distance, look-at point in the square."""
    el = np.deg2rad(rng.uniform(*ranges.elevation_deg, size=n))
    az = rng.uniform(*ranges.azimuth, size=n)
    dist = rng.uniform(*ranges.distance, size=n)
    half = ranges.square / 2
    target = np.column_stack([rng.uniform(-half, half, size=(n, 2)), np.zeros(n)])
    return {"azimuth": az, "elevation": el, "distance": dist, "target": target}


def camera_eye(azimuth, elevation, distance) -> np.ndarray:
    """Camera position(s), distance measured from the table centre (5.3.3 step 2)."""
    az, el, d = (np.asarray(x, float) for x in (azimuth, elevation, distance))
    return np.stack([d * np.cos(el) * np.cos(az), d * np.cos(el) * np.sin(az), d * np.sin(el)], axis=-1)


def robot_camera(azimuth: float, elevation_deg: float, distance: float) -> dict[str, np.ndarray]:
    """The fixed camera of the real robot (Boris; the red point of Figure 5.8), looking at the table centre; the
    pose is config `sim.robot_camera`."""
    return {
        "azimuth": np.array([azimuth]),
        "elevation": np.deg2rad([elevation_deg]),
        "distance": np.array([distance]),
        "target": np.zeros((1, 3)),
    }


def weight_range_g(row: Mapping[str, Any]) -> tuple[float, float]:
    """A catalogue row's weight range in grams; Table 5.1's class range when the catalogue lacks the columns."""
    lo, hi = row.get("weight_min_g"), row.get("weight_max_g")
    if lo is None or hi is None or (isinstance(lo, float) and math.isnan(lo)):
        return WEIGHT_RANGES_G.get(str(row["class_name"]), (50, 500))
    return float(lo), float(hi)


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
    """n scenes over the catalogue's objects of `split` (each object equally likely), as a SCENE_SCHEMA table."""
    objs = catalog[catalog["split"] == split] if "split" in catalog else catalog
    if objs.empty:
        objs = catalog  # a split without objects of its own (tiny profiles) borrows the whole set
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
                "cam_azimuth": cams["azimuth"].tolist(),
                "cam_elevation": cams["elevation"].tolist(),
                "cam_distance": cams["distance"].tolist(),
                "cam_target": cams["target"].tolist(),
                "reference_view": int(rng.integers(ranges.views)),
                "seed": int(seed),
            }
        )
    return pd.DataFrame(rows, columns=SCENE_SCHEMA.names)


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
    """A compiled scene: model, the ids the executor and the camera need, and the object's initial pose."""

    model: mujoco.MjModel
    object_body: int
    object_qpos: int  # qpos address of the object's free joint
    object_geoms: np.ndarray
    table_geom: int
    hand: bool
    row: dict = field(default_factory=dict)
    hand_geoms: np.ndarray = field(default_factory=lambda: np.zeros(0, int))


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
    spec.worldbody.add_camera(name="depth_camera", pos=[0, 0, 1], fovy=camera_fovy)  # moved per view (camera.py)
    obj_spec = load_object_spec(source if source is not None else row["model_path"])
    _scale_object(obj_spec, float(row.get("scale", 1.0)))
    base_z = 0.0
    if row.get("placement") == "in_water_cup":
        base_z = _add_cup(spec, float(row["pos_x"]), float(row["pos_y"]))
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
        hand_bodies = [b for b in range(model.nbody) if b == fk_root or H.HandFK._under(model, b, fk_root)]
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
    )
    _rest_on_support(sc, base_z)
    return sc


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


def initial_state(
    sc: Scene,
    settle_s: float = 0.3,
    hand_pose: tuple[np.ndarray, np.ndarray] | None = None,
    ctrl: np.ndarray | None = None,
) -> np.ndarray:
    """The scene's initial state (mjSTATE_FULLPHYSICS): the object settled on its support under gravity
    (with the hand parked out of reach), then the hand put at `hand_pose` with the mocap on it."""
    m = sc.model
    d = mujoco.MjData(m)
    if sc.hand:
        park = np.array([0.0, 0.0, 2.0])
        _place_hand(m, d, park, np.array([1.0, 0, 0, 0]), ctrl)
    for _ in range(int(round(settle_s / m.opt.timestep))):
        mujoco.mj_step(m, d)
    d.qvel[:] = 0
    if sc.hand and hand_pose is not None:
        _place_hand(m, d, hand_pose[0], hand_pose[1], ctrl)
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
