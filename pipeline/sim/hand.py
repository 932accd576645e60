"""The Shadow Dexterous Hand on a floating wrist, its waypoints, preshapes and batched forward kinematics.

The thesis used the DLR-II hand driven by an impedance controller (Section 5.4); that model is not public, so
(docs/architecture.md section 6.1) we use the Shadow hand that ships with `gymnasium-robotics` (24 hinge joints, 20 position
actuators). Its fixed mount is replaced by a free joint on the hand root (`robot0:hand mount`) welded to a mocap
body: the soft weld behaves like an impedance controller on the wrist pose. Settings follow
`docs/architecture.md section 6.1`: gravity compensation on every hand body, actuator gains x5, the two stray thumb boxes
made non-colliding, the hand's friction set explicitly so the object's sampled friction decides (MuJoCo takes the
max of the two geoms').

A waypoint (Section 5.3.3) is 27 numbers.  We keep them in MuJoCo's own control order, the state spec
`CTRL | MOCAP_POS | MOCAP_QUAT`, so a waypoint sequence is directly a `mujoco.rollout` control sequence:

    waypoint[0:20]  = actuator targets (rad), in `ACTUATORS` order
    waypoint[20:23] = wrist (mocap) position, metres, world frame
    waypoint[23:27] = wrist (mocap) orientation, unit quaternion (w, x, y, z)

The thesis lists the same numbers as (position 3, quaternion 4, joints 20); `to_thesis_order` reorders.

Forward kinematics (`HandFK`) is a vectorised numpy pass over the hand's kinematic tree for N configurations at
once (root pose + 24 joint angles -> every body's and every collision geom's world pose), checked against
MuJoCo's `mj_kinematics` in tests/sim/test_hand.py; the generative model (Section 5.2, Eq. 5.8) calls it on whole
batches of candidate poses.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from pipeline.core.transforms import mat_to_quat, quat_to_mat, skew

ROOT_BODY = "robot0:hand mount"
ROOT_JOINT = "hand_free"
MOCAP_BODY = "hand_target"
PREFIX = "robot0:"

NCTRL = 20
NWAYPOINT = 27
CTRL = slice(0, 20)
POS = slice(20, 23)
QUAT = slice(23, 27)
CONTROL_SPEC = (
    mujoco.mjtState.mjSTATE_CTRL.value
    | mujoco.mjtState.mjSTATE_MOCAP_POS.value
    | mujoco.mjtState.mjSTATE_MOCAP_QUAT.value
)

#: The 20 actuators in the model's order (actuator i drives joint `robot0:<name>`).
ACTUATORS = (
    "WRJ1 WRJ0 FFJ3 FFJ2 FFJ1 MFJ3 MFJ2 MFJ1 RFJ3 RFJ2 RFJ1 LFJ4 LFJ3 LFJ2 LFJ1 THJ4 THJ3 THJ2 THJ1 THJ0".split()
)
#: The 24 hinge joints in qpos order (after the root's free joint).
JOINTS = (
    "WRJ1 WRJ0 FFJ3 FFJ2 FFJ1 FFJ0 MFJ3 MFJ2 MFJ1 MFJ0 RFJ3 RFJ2 RFJ1 RFJ0 "
    "LFJ4 LFJ3 LFJ2 LFJ1 LFJ0 THJ4 THJ3 THJ2 THJ1 THJ0"
).split()
#: Passive distal joints (J0) are tied to J1 by fixed tendons: q0 = TENDON_RATIO * q1 (coefficients 0.00805/0.00705).
TENDON_RATIO = 0.00805 / 0.00705


def _preshape(**targets: float) -> np.ndarray:
    out = np.zeros(NCTRL)
    for name, value in targets.items():
        out[ACTUATORS.index(name)] = value
    return out


#: Open preshape: fingers straight, thumb abducted in the palm's plane (so it does not stick out in front of the
#: palm and push the object away on the approach, docs/architecture.md section 6.1).
OPEN = _preshape()
#: Closed (power) preshape: proximal and middle flexion near their limits, thumb wrapped (targets past contact
#: so the position servos squeeze with their capped force).
CLOSED = _preshape(
    FFJ2=1.4,
    FFJ1=1.2,
    MFJ2=1.4,
    MFJ1=1.2,
    RFJ2=1.4,
    RFJ1=1.2,
    LFJ2=1.4,
    LFJ1=1.2,
    THJ4=1.0,
    THJ3=1.2,
    THJ2=0.2,
    THJ1=0.5,
    THJ0=-0.6,
)
#: Pinch preshape (thumb against index and middle fingertips), for the small-object grasps of Figure 5.11.
#: Ring and little fingers stay straight (in the palm's plane) so they do not strike the object's top.
PINCH_OPEN = _preshape(FFJ2=0.2, MFJ2=0.2, THJ4=0.9, THJ3=1.1, THJ0=-0.1)
PINCH_CLOSED = _preshape(FFJ2=1.0, FFJ1=0.8, MFJ2=1.0, MFJ1=0.8, THJ4=1.0, THJ3=1.2, THJ2=0.2, THJ1=0.5, THJ0=-0.5)
PRESHAPES = {"power": (OPEN, CLOSED), "pinch": (PINCH_OPEN, PINCH_CLOSED)}


def asset_dir() -> Path:
    """The Shadow hand's MJCF folder inside the installed `gymnasium_robotics` package."""
    import importlib.util

    spec = importlib.util.find_spec("gymnasium_robotics")
    if spec is None or spec.origin is None:
        raise RuntimeError("gymnasium-robotics is not installed: the Shadow hand model ships with it")
    return Path(spec.origin).parent / "envs" / "assets" / "hand"


@dataclass(frozen=True)
class HandSettings:
    """Hand settings of docs/architecture.md section 6.1 (defaults are the measured ones; config `sim.physics` sets
    gain_scale and hand_friction, tests/sim/test_sim_defaults.py keeps the two equal)."""

    gain_scale: float = 5.0
    gravcomp: bool = True
    friction: float = 0.5  # hand geoms; contact friction = max(hand, object), so the object's sample decides
    weld_solref: tuple[float, float] = (0.02, 1.0)

    @classmethod
    def from_config(cls, physics: Mapping[str, Any]) -> HandSettings:
        """From the validated config section `sim.physics`."""
        return cls(gain_scale=float(physics["gain_scale"]), friction=float(physics["hand_friction"]))


def hand_spec(settings: HandSettings = HandSettings()) -> mujoco.MjSpec:
    """An MjSpec with the Shadow hand on a free joint welded to the mocap body `hand_target`.

    The root frame is the package's mount frame: the forearm runs along +z, fingers point along +z, the palm faces
    -y, the thumb sits on the +x side.  Nothing else is in the world (no floor, no light).
    """
    # from_file resolves the package's includes (shared.xml, robot.xml) and mesh folders in place.
    with _quiet_cwd(asset_dir()):
        spec = mujoco.MjSpec.from_file(str(asset_dir() / "reach.xml"))
    for name in ("floor0",):
        spec.delete(spec.geom(name))
        spec.delete(spec.body(name))
    for light in list(spec.lights):
        spec.delete(light)
    for sensor in list(spec.sensors):  # jointpos/touch: we read qpos; contacts come from our own sensors
        spec.delete(sensor)
    spec.modelname = "shadow_hand_floating"

    root = spec.body(ROOT_BODY)
    root.pos = [0, 0, 0]
    root.quat = [1, 0, 0, 0]
    root.alt.euler = [0, 0, 0]
    root.add_freejoint(name=ROOT_JOINT)
    target = spec.worldbody.add_body(name=MOCAP_BODY, mocap=True)
    target.add_geom(
        type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.01, 0, 0], contype=0, conaffinity=0, group=5, rgba=[1, 0, 0, 0.3]
    )
    eq = spec.add_equality(
        type=mujoco.mjtEq.mjEQ_WELD,
        name="wrist_weld",
        name1=MOCAP_BODY,
        name2=ROOT_BODY,
        objtype=mujoco.mjtObj.mjOBJ_BODY,
    )
    eq.data = np.array([0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 1, 0], dtype=float)  # anchor, relpose identity, torquescale
    eq.solref = list(settings.weld_solref)

    for body in spec.bodies:
        if body.name.startswith(PREFIX) or body.name == ROOT_BODY:
            if settings.gravcomp:
                body.gravcomp = 1.0
    for geom in spec.geoms:
        if not geom.name.startswith(PREFIX):
            continue
        if geom.name in (PREFIX + "V_thbase", PREFIX + "V_thhub"):
            geom.contype = 0
            geom.conaffinity = 0
        geom.friction = [settings.friction, geom.friction[1], geom.friction[2]]
    for act in spec.actuators:
        act.gainprm[0] *= settings.gain_scale
        act.biasprm[1] *= settings.gain_scale
    return spec


class _quiet_cwd:
    """Run a block in another working directory (MjSpec.from_file resolves relative includes from the file)."""

    def __init__(self, path: Path):
        self.path = path

    def __enter__(self):
        self.old = os.getcwd()
        os.chdir(self.path)

    def __exit__(self, *exc):
        os.chdir(self.old)


def set_physics(
    spec: mujoco.MjSpec,
    timestep: float = 0.004,
    impratio: float = 10.0,
    noslip_iterations: int = 0,
    iterations: int = 50,
) -> None:
    """Solver settings that made grasps hold (docs/architecture.md section 6.1): implicitfast, elliptic cones, Newton,
    impratio 10 (without it a held can creeps out of the hand within 1.5-3 s)."""
    opt = spec.option
    opt.timestep = timestep
    opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    opt.solver = mujoco.mjtSolver.mjSOL_NEWTON
    opt.impratio = impratio
    opt.noslip_iterations = noslip_iterations
    opt.iterations = iterations


@functools.lru_cache(maxsize=4)
def hand_model(settings: HandSettings = HandSettings()) -> mujoco.MjModel:
    """The hand alone, compiled (cached): for forward kinematics and tests."""
    spec = hand_spec(settings)
    set_physics(spec)
    return spec.compile()


# ----------------------------------------------------------------------------------------------
# Waypoints
# ----------------------------------------------------------------------------------------------
def ctrl_range(model: mujoco.MjModel | None = None) -> np.ndarray:
    """(20, 2) actuator control ranges."""
    m = model or hand_model()
    return np.array([m.actuator(PREFIX + "A_" + a).ctrlrange for a in ACTUATORS])


def waypoint(pos, quat, ctrl) -> np.ndarray:
    """Pack wrist position(s) (..., 3), quaternion(s) (..., 4, wxyz) and actuator targets (..., 20) into 27-vectors."""
    pos, quat, ctrl = (np.asarray(x, float) for x in (pos, quat, ctrl))
    lead = np.broadcast_shapes(pos.shape[:-1], quat.shape[:-1], ctrl.shape[:-1])
    out = np.empty(lead + (NWAYPOINT,))
    out[..., CTRL] = np.broadcast_to(ctrl, lead + (NCTRL,))
    out[..., POS] = np.broadcast_to(pos, lead + (3,))
    q = np.broadcast_to(quat, lead + (4,))
    out[..., QUAT] = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return out


def to_thesis_order(w: np.ndarray) -> np.ndarray:
    """27-vectors from MuJoCo control order (ctrl, pos, quat) to the thesis's (pos, quat, joints)."""
    return np.concatenate([w[..., POS], w[..., QUAT], w[..., CTRL]], axis=-1)


def from_thesis_order(w: np.ndarray) -> np.ndarray:
    """Inverse of `to_thesis_order`."""
    return np.concatenate([w[..., 7:27], w[..., 0:3], w[..., 3:7]], axis=-1)


def ctrl_to_joints(ctrl: np.ndarray) -> np.ndarray:
    """Actuator targets (..., 20) -> the 24 joint angles they ask for (passive J0 = TENDON_RATIO * J1, clipped)."""
    ctrl = np.asarray(ctrl, float)
    out = np.zeros(ctrl.shape[:-1] + (len(JOINTS),))
    for i, a in enumerate(ACTUATORS):
        out[..., JOINTS.index(a)] = ctrl[..., i]
    for f in ("FF", "MF", "RF", "LF"):
        out[..., JOINTS.index(f + "J0")] = np.clip(TENDON_RATIO * ctrl[..., ACTUATORS.index(f + "J1")], 0, 1.571)
    return out


# ----------------------------------------------------------------------------------------------
# Batched forward kinematics
# ----------------------------------------------------------------------------------------------
def _mm(a: np.ndarray, c: np.ndarray) -> np.ndarray:
    """(N, 3, 3) @ constant (3, 3) as one matrix product."""
    return (np.ascontiguousarray(a).reshape(-1, 3) @ c).reshape(a.shape)


def _mv(a: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(N, 3, 3) @ constant (3,)."""
    return (np.ascontiguousarray(a).reshape(-1, 3) @ v).reshape(a.shape[:-1])


def is_descendant(m: mujoco.MjModel, b: int, root: int) -> bool:
    """Whether body `b` lies below body `root` in the model's kinematic tree (`root` itself is not)."""
    while b > 0:
        b = int(m.body_parentid[b])
        if b == root:
            return True
    return False


class HandFK:
    """Forward kinematics of every hand body (and collision geom) for N configurations at once.

    `HandFK()(root_pos (N,3), root_quat (N,4), joints (N,24))` returns (xpos (N,B,3), xmat (N,B,3,3)) for the
    B bodies in `self.bodies` (the root and every `robot0:` link, in MuJoCo's body order), equal to MuJoCo's
    `data.xpos`/`data.xmat` after `mj_kinematics` (tests/sim/test_hand.py).  One numpy pass over the tree: the loop
    runs over the ~25 bodies, every operation is vectorised over N.  Used by the generative model's Eq. 5.8
    objective, which evaluates link poses of whole batches of candidate grasps.
    """

    def __init__(self, model: mujoco.MjModel | None = None):
        m = model or hand_model()
        self.model = m
        root = m.body(ROOT_BODY).id
        # Hand bodies = root's subtree, in body order (parents precede children in MuJoCo).
        self.body_ids = np.array([b for b in range(m.nbody) if b == root or is_descendant(m, b, root)])
        self.bodies = [m.body(int(b)).name for b in self.body_ids]
        self._local = {int(b): i for i, b in enumerate(self.body_ids)}
        self.parent = np.array([self._local.get(int(m.body_parentid[b]), -1) for b in self.body_ids])
        self.pos = m.body_pos[self.body_ids].copy()
        self.rot = quat_to_mat(m.body_quat[self.body_ids])
        jnames = [PREFIX + j for j in JOINTS]
        self.joint_ids = np.array([m.joint(n).id for n in jnames])
        # Per body: list of (joint column, anchor, axis) in joint order.
        self.body_joints: list[list[tuple[int, np.ndarray, np.ndarray]]] = [[] for _ in self.body_ids]
        for col, j in enumerate(self.joint_ids):
            b = self._local[int(m.jnt_bodyid[j])]
            self.body_joints[b].append((col, m.jnt_pos[j].copy(), m.jnt_axis[j].copy()))
        self._hinges = []
        for joints_b in self.body_joints:
            row = []
            for col, anchor, axis in joints_b:
                k = skew(axis)
                row.append((col, anchor if np.any(anchor) else None, k, k @ k))
            self._hinges.append(row)
        self.hinges = self._hinges  # per body: (joint column, anchor or None, K, K^2), for compiled kinematics
        geoms = [g for g in range(m.ngeom) if int(m.geom_bodyid[g]) in self._local and m.geom_contype[g]]
        self.geom_ids = np.array(geoms, dtype=int)
        self.geoms = [m.geom(int(g)).name for g in self.geom_ids]
        self.geom_body = np.array([self._local[int(m.geom_bodyid[g])] for g in self.geom_ids], dtype=int)
        self.geom_pos = m.geom_pos[self.geom_ids].copy()
        self.geom_rot = quat_to_mat(m.geom_quat[self.geom_ids])

    def index(self, body: str) -> int:
        """Column of a body (`robot0:palm` or `palm`) in the output arrays."""
        name = body if body in self.bodies else PREFIX + body
        return self.bodies.index(name)

    def __call__(
        self, root_pos: np.ndarray, root_quat: np.ndarray, joints: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        root_pos = np.atleast_2d(np.asarray(root_pos, float))
        joints = np.atleast_2d(np.asarray(joints, float))
        n = max(len(root_pos), len(joints))
        xpos = np.empty((n, len(self.body_ids), 3))
        xmat = np.empty((n, len(self.body_ids), 3, 3))
        root_rot = quat_to_mat(np.atleast_2d(root_quat))
        for b in range(len(self.body_ids)):
            p = self.parent[b]
            if p < 0:  # the free-joint root: its pose is the given root pose
                pb = np.broadcast_to(root_pos, (n, 3))
                rb = np.ascontiguousarray(np.broadcast_to(root_rot, (n, 3, 3)))
            else:
                rp = xmat[:, p]
                pb = xpos[:, p] + _mv(rp, self.pos[b])
                rb = _mm(rp, self.rot[b])
            for col, anchor, k1, k2 in self._hinges[b]:
                # Hinge about the axis through `anchor` (body frame): x' = x + R a - R' a, R' = R Rot(axis, q),
                # R Rot = R + sin q (R K) + (1 - cos q) (R K^2) (Rodrigues; K the axis's cross-product matrix),
                # so every product is a constant-matrix one (one BLAS call over all N).
                q = joints[:, col][:, None, None]
                rq = rb + np.sin(q) * _mm(rb, k1) + (1 - np.cos(q)) * _mm(rb, k2)
                if anchor is not None:
                    pb = pb + _mv(rb, anchor) - _mv(rq, anchor)
                rb = rq
            xpos[:, b] = pb
            xmat[:, b] = rb
        return xpos, xmat

    def geom_poses(self, xpos: np.ndarray, xmat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Collision geoms' world poses (N, G, 3), (N, G, 3, 3) from body poses."""
        pb, rb = xpos[:, self.geom_body], xmat[:, self.geom_body]
        return pb + np.einsum("ngij,gj->ngi", rb, self.geom_pos), rb @ self.geom_rot


def palm_offset(model: mujoco.MjModel | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Pose of the grasp frame (palm surface centre; x = finger direction, z = palm normal out of the palm, y = z cross x towards the little finger) in the root frame,
    at zero joint angles: handy for scripted and random grasps that place the palm rather than the wrist."""
    fk = HandFK(model)
    xpos, xmat = fk(np.zeros(3), np.array([1.0, 0, 0, 0]), np.zeros(len(JOINTS)))
    palm = fk.index("palm")
    centre = xpos[0, palm] + xmat[0, palm] @ np.array([0.011, -0.0111, 0.038])
    # Fingers along +z, palm faces -y, thumb on +x: grasp x = root z, grasp z = -root y, y = z cross x.
    rot = np.stack([np.array([0, 0, 1.0]), np.array([-1.0, 0, 0]), np.array([0, -1.0, 0])], axis=1)
    return centre, xmat[0, palm] @ rot


def wrist_from_palm(palm_pos: np.ndarray, palm_rot: np.ndarray, model: mujoco.MjModel | None = None):
    """Root (wrist) pose that puts the grasp frame at (palm_pos (...,3), palm_rot (...,3,3)): returns (pos, quat)."""
    c, r = palm_offset(model)
    root_rot = np.asarray(palm_rot) @ r.T
    root_pos = np.asarray(palm_pos) - np.einsum("...ij,j->...i", root_rot, c)
    return root_pos, mat_to_quat(root_rot)
