"""What an executed grasp's states say, and the demonstration recorded from them (thesis 5.2.1, 5.2.2).

Thesis Section 5.2.1: "during the demonstration of a grasp, the final hand pose, along with the object's model, is
recorded"; Section 5.2.2: "the configurations of the hand ... [are] saved at a number of points along the
trajectory".  `record` keeps a grasp found by the demonstrator (`pipeline.grasping.generative.demonstration`) "as a human
demonstration would be": the commanded waypoints and closing targets, and the hand as the simulator actually had
it -- wrist pose and the 24 joint angles at each waypoint of the approach and at the grip after closing (not the
commanded targets: contacts and the passive J0 joints keep the real joints away from them, and the generative
model's contact models, Eq. 5.3-5.4, need the real link poses) -- with the object's settled pose, its pose at the
grip and the hand-object contacts at the grip (`grip_contacts`).  `settled_grip` places the grip on the object's
settled pose, the pose its views show.

The measures the search scores executed grasps by, from the executor's states (`pipeline.sim.rollout`,
mjSTATE_FULLPHYSICS vectors): `phase_steps` (where the approach ends, the grip is reached, the lift ends),
`palm_poses`, `in_hand_motion` (the object's slip and turn relative to the palm) and `object_motion` (in the world).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import mujoco
import numpy as np
import pandas as pd

from pipeline.core import transforms as T
from pipeline.grasping.generative.grasp_strategy import ObjectGeometry
from pipeline.grasping.generative.grasp_types import GraspType, hand_fk
from pipeline.sim import hand as H
from pipeline.sim import rollout as R
from pipeline.sim import scenes as S
from pipeline.sim.rollout import state_layout
from pipeline.sim.sensors import HAND_OBJECT

NWAYPOINTS = R.NWAYPOINTS


# ----------------------------------------------------------------------------------------------
# The executor's states: layout, phases, the palm and the object's motion
# ----------------------------------------------------------------------------------------------
def hand_addresses(m: mujoco.MjModel) -> tuple[int, np.ndarray]:
    """qpos addresses of the hand's root joint and of its 24 joints (`pipeline.sim.hand.JOINTS` order)."""
    root = int(m.jnt_qposadr[m.joint(H.ROOT_JOINT).id])
    joints = np.array([m.jnt_qposadr[m.joint(H.PREFIX + j).id] for j in H.JOINTS])
    return root, joints


def phase_steps(timing: R.Timing, dt: float) -> dict[str, int]:
    n_app = int(round(timing.approach_s / dt))
    n_close = int(round(timing.close_s / dt))
    n_lift = int(round(timing.lift_s / dt))
    return {"approach": n_app, "grip": n_app + n_close - 1, "lift_end": n_app + n_close + n_lift - 1}


def palm_poses(scene: S.Scene, states: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World pose of the palm body, (K, 3) and (K, 3, 3), in states (K, nstate) (batched forward kinematics)."""
    m = scene.model
    q = state_layout(m)["qpos"].start
    hq, jq = hand_addresses(m)
    s = np.nan_to_num(np.atleast_2d(states))
    quat = s[:, q + hq + 3 : q + hq + 7]
    quat = np.where(np.linalg.norm(quat, axis=1, keepdims=True) > 0, quat, [1.0, 0, 0, 0])
    fk = hand_fk()
    xpos, xmat = fk(s[:, q + hq : q + hq + 3], quat, s[:, q + jq])
    palm = fk.index("palm")
    return xpos[:, palm], xmat[:, palm]


def in_hand_motion(scene: S.Scene, state: np.ndarray, i0: int, i1: int) -> tuple[np.ndarray, np.ndarray]:
    """Object translation (m) and rotation (rad) relative to the palm between steps i0 and i1 of states
    (K, nstep, nstate): the slip and turn of the object in the hand.  Relative to the palm, not the wrist mount:
    the squeeze deflects the actuated wrist joints by about 0.1 rad, which springs back during the lift."""
    m = scene.model
    oq = state_layout(m)["qpos"].start + scene.object_qpos
    rel = []
    for i in (i0, i1):
        s = np.nan_to_num(state[:, i])
        pp, pr = palm_poses(scene, s)
        op, oqt = s[:, oq : oq + 3], s[:, oq + 3 : oq + 7]
        orot = T.quat_to_mat(np.where(np.linalg.norm(oqt, axis=1, keepdims=True) > 0, oqt, [1.0, 0, 0, 0]))
        rel.append((np.einsum("kji,kj->ki", pr, op - pp), np.swapaxes(pr, 1, 2) @ orot))
    trans = np.linalg.norm(rel[1][0] - rel[0][0], axis=1)
    dr = np.swapaxes(rel[0][1], 1, 2) @ rel[1][1]
    rot = np.arccos(np.clip((np.trace(dr, axis1=1, axis2=2) - 1) / 2, -1, 1))
    return trans, rot


def object_motion(scene: S.Scene, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Object translation (m) and rotation (rad) in the world between states a and b (K, nstate)."""
    oq = state_layout(scene.model)["qpos"].start + scene.object_qpos
    a, b = np.nan_to_num(np.atleast_2d(a)), np.nan_to_num(np.atleast_2d(b))
    trans = np.linalg.norm(b[:, oq : oq + 3] - a[:, oq : oq + 3], axis=1)
    dq = T.quat_mul(T.quat_conj(a[:, oq + 3 : oq + 7]), b[:, oq + 3 : oq + 7])
    rot = 2 * np.arccos(np.clip(np.abs(dq[:, 0]) / np.maximum(np.linalg.norm(dq, axis=1), 1e-12), 0, 1))
    return trans, rot


# ----------------------------------------------------------------------------------------------
# Recording (5.2.1, 5.2.2)
# ----------------------------------------------------------------------------------------------
def grip_contacts(scene: S.Scene, state: np.ndarray) -> tuple[list[str], np.ndarray]:
    """Hand-object contacts in a state: the hand body (link) of each, and the contact position (world)."""
    m = scene.model
    d = mujoco.MjData(m)
    mujoco.mj_setState(m, d, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    mujoco.mj_forward(m, d)
    obj = set(int(g) for g in scene.object_geoms)
    hand = set(int(g) for g in scene.hand_geoms)
    links, pos = [], []
    for c in d.contact[: d.ncon]:
        g1, g2 = int(c.geom1), int(c.geom2)
        if (g1 in obj and g2 in hand) or (g2 in obj and g1 in hand):
            g = g2 if g1 in obj else g1
            links.append(m.body(int(m.geom_bodyid[g])).name.removeprefix(H.PREFIX))
            pos.append(np.array(c.pos))
    return links, np.array(pos).reshape(-1, 3)


def record(
    gt: GraspType,
    row: Mapping[str, Any],
    scene: S.Scene,
    geo: ObjectGeometry,
    base: np.ndarray,
    waypoints: np.ndarray,
    close_ctrl: np.ndarray,
    params: np.ndarray,
    res: R.RolloutResult,
    i: int,
    timing: R.Timing,
) -> dict:
    """A demonstration as a human one is recorded (5.2.1, 5.2.2): the commanded trajectory, and the hand as the
    simulator had it -- wrist pose and 24 joint angles at each waypoint time of the approach and at the grip
    (after closing) -- with the object's settled pose, its pose at the grip and the grip's contacts."""
    m = scene.model
    lay = state_layout(m)
    q = lay["qpos"].start
    hq, jq = hand_addresses(m)
    oq = q + scene.object_qpos
    steps = phase_steps(timing, res.timestep)
    st = res.state[i]
    # waypoint k is reached at approach step k (n_app / 9) - 1 (control_sequence's schedule); waypoint 0 = start
    at = [None] + [int(round(k * steps["approach"] / (NWAYPOINTS - 1))) - 1 for k in range(1, NWAYPOINTS)]
    init = R.initial_states(scene, base, waypoints[None, 0])[0]
    app = np.stack([init if a is None else st[a] for a in at])
    grip = st[steps["grip"]]
    links, cpos = grip_contacts(scene, grip)
    o = res.outcomes.iloc[i]
    return {
        "row": dict(row),
        "waypoints": np.asarray(waypoints, float),
        "close_ctrl": np.asarray(close_ctrl, float),
        "params": np.asarray(params, float),
        "approach_wrist_pos": app[:, q + hq : q + hq + 3],
        "approach_wrist_quat": app[:, q + hq + 3 : q + hq + 7],
        "approach_joints": app[:, q + jq],
        "grip_wrist_pos": grip[q + hq : q + hq + 3],
        "grip_wrist_quat": grip[q + hq + 3 : q + hq + 7],
        "grip_joints": grip[q + jq],
        "object_pos": geo.pos.copy(),
        "object_quat": geo.quat,
        "object_grip_pos": grip[oq : oq + 3],
        "object_grip_quat": grip[oq + 3 : oq + 7],
        "object_lo": geo.lo.copy(),
        "object_hi": geo.hi.copy(),
        "contact_links": links,
        "contact_pos": cpos,
        "lift_gain_m": float(o["lift_gain_m"]),
        "hold_trans_m": float(o["hold_trans_m"]),
        "hold_rot_rad": float(o["hold_rot_rad"]),
        "contacts_end": int(o["contacts_end"]),
        # the whole executed trajectory, for MCAP (not stored in the table)
        "trajectory": {
            "timestep": res.timestep,
            "wrist_pos": st[:, q + hq : q + hq + 3],
            "wrist_quat": st[:, q + hq + 3 : q + hq + 7],
            "joints": st[:, q + jq],
            "object_pos": st[:, oq : oq + 3],
            "object_quat": st[:, oq + 3 : oq + 7],
        },
    }


def pose_mat(pos, quat) -> np.ndarray:
    """The 4 x 4 homogeneous matrix of a pose (position, quaternion w, x, y, z)."""
    t = np.eye(4)
    t[:3, :3] = T.quat_to_mat(np.asarray(quat, float))
    t[:3, 3] = pos
    return t


def settled_grip(demo: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """The grip's wrist pose relative to the object, placed on the object's settled pose (the pose its views
    show): T_settled T_object_at_grip^-1 T_wrist_at_grip.  Closing moves the object a little (`push_m`); the
    contact models (Eq. 5.3-5.4) need the hand where it holds the object, relative to the cloud."""
    t = (
        pose_mat(demo["object_pos"], demo["object_quat"])
        @ np.linalg.inv(pose_mat(demo["object_grip_pos"], demo["object_grip_quat"]))
        @ pose_mat(demo["grip_wrist_pos"], demo["grip_wrist_quat"])
    )
    return t[:3, 3].copy(), T.mat_to_quat(t[:3, :3])


def score_attempts(
    gt: GraspType, scene: S.Scene, res: R.RolloutResult, timing: R.Timing, cfg, base: np.ndarray
) -> pd.DataFrame:
    """Per executed grasp: first-waypoint contact, how far closing pushed the object from its settled pose
    (`push_m`, `push_rad`: the demonstration's views show the settled pose, so the grip must match it), in-hand
    slip from the grip to the end of the hold (`slip_m`, `slip_rad`), whether it qualifies as a demonstration,
    the links touching the object at the grip and whether they make the type's grasp (`GraspType.grip_matches`),
    and its stability score (push + slip, scaled; lower is better)."""
    o = res.outcomes
    steps = phase_steps(timing, res.timestep)
    slip, turn = in_hand_motion(scene, res.state, steps["grip"], res.state.shape[1] - 1)
    push, push_rot = object_motion(scene, np.broadcast_to(base, res.state[:, 0].shape), res.state[:, steps["grip"]])
    first_contact = res.sensordata[:, 0, HAND_OBJECT] > 0  # hand-object contact after the first step
    links = [""] * len(o)
    intended = np.zeros(len(o), bool)
    for i in np.flatnonzero(o["success"].to_numpy()):  # contacts only where they can matter
        got = grip_contacts(scene, res.state[i, steps["grip"]])[0]
        links[i] = " ".join(sorted(set(got)))
        intended[i] = gt.grip_matches(got)
    qualified = (
        o["success"].to_numpy()
        & intended
        & ~o["table_collision"].to_numpy()
        & ~first_contact
        & (o["contacts_end"].to_numpy() > 0)
        & (slip <= cfg.max_slip_m)
        & (turn <= cfg.max_slip_rad)
        & (push <= cfg.max_slip_m)
        & (push_rot <= cfg.max_slip_rad)
    )
    score = (slip + push) / cfg.slip_scale_m + (turn + push_rot) / cfg.slip_scale_rad
    return pd.DataFrame(
        {
            "first_contact": first_contact,
            "grip_links": links,
            "intended": intended,
            "push_m": push,
            "push_rad": push_rot,
            "slip_m": slip,
            "slip_rad": turn,
            "qualified": qualified,
            "score": score,
        }
    )
