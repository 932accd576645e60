"""The open-loop grasp executor (thesis Section 5.3.3 step 5 and its success criterion; Section 5.5 on collisions).

A candidate grasp is 10 waypoints of 27 numbers (pipeline.sim.hand: actuator targets | wrist position | wrist
quaternion, MuJoCo's `CTRL | MOCAP_POS | MOCAP_QUAT` control spec) plus the closing actuator targets.  It runs in the
scene's initial state: the hand starts at waypoint 0, follows the waypoints (approach), closes the fingers, lifts by
`lift_height` and holds for `hold_s` (2 s).  Because nothing depends on feedback, the whole control sequence is
precomputed (`control_sequence`, vectorised over candidates) and run in C by `mujoco.rollout` on all threads.

Outcome (5.3.3): `success` when the object is lifted (its height gain at the start and at the end of the hold is at
least `success_fraction` x lift height) and held for the 2 s; otherwise `failure`; a simulator blow-up (NaN, a
reset, absurd velocities) is the recorded outcome `unstable`, counted, never a crash.  Stability: the object's
translation and rotation relative to the hand during the hold.  `table_collision`: a hand-table contact during
approach or closing (such grasps are flagged and left out later, as in Section 5.5).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any

import mujoco
import mujoco.rollout
import numpy as np
import pandas as pd
import pyarrow as pa

from pipeline.core import transforms as T
from pipeline.core.io import FRAME_TRANSFORM_SCHEMA, foxglove_time, frame_transform
from pipeline.sim import hand as H
from pipeline.sim.scenes import Scene, initial_state
from pipeline.sim.sensors import HAND_OBJECT, HAND_TABLE, NET_FORCE, OBJECT_TABLE

OUTCOMES = ("success", "failure", "unstable")
NWAYPOINTS = 10


@dataclass(frozen=True)
class Timing:
    """Phases of a grasp, seconds (config `sim.executor`).  5.3.3: lifted 1 m and held for 2 s."""

    approach_s: float = 1.5
    close_s: float = 0.5
    lift_s: float = 2.0
    hold_s: float = 2.0
    lift_height: float = 1.0
    success_fraction: float = 0.5
    settle_s: float = 0.3

    @property
    def total_s(self) -> float:
        return self.approach_s + self.close_s + self.lift_s + self.hold_s

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any]) -> Timing:
        return cls(**{k: float(v) for k, v in cfg.items() if k in cls.__dataclass_fields__})


def control_sequence(
    waypoints: np.ndarray, close_ctrl: np.ndarray, timestep: float, timing: Timing = Timing()
) -> np.ndarray:
    """(K, 10, 27) waypoints + (K, 20) closing targets -> (K, nstep, 27) controls, one row per physics step.

    Approach: piecewise-linear through the waypoints (nlerp for the wrist quaternion), equal time per segment.
    Close: actuator targets ramp to `close_ctrl`, the wrist stays.  Lift: the wrist rises by `lift_height` on a
    smoothstep profile.  Hold: constant.
    """
    w = np.asarray(waypoints, float)
    if w.ndim == 2:
        w = w[None]
    close_ctrl = np.broadcast_to(np.asarray(close_ctrl, float), (len(w), H.NCTRL))
    k, nw, _ = w.shape
    n_app = int(round(timing.approach_s / timestep))
    n_close = int(round(timing.close_s / timestep))
    n_lift = int(round(timing.lift_s / timestep))
    n_hold = int(round(timing.hold_s / timestep))
    out = np.empty((k, n_app + n_close + n_lift + n_hold, H.NWAYPOINT))
    # approach
    s = (np.arange(n_app) + 1) / n_app * (nw - 1)
    i0 = np.minimum(np.floor(s).astype(int), nw - 2)
    a = (s - i0)[None, :, None]
    w0, w1 = w[:, i0], w[:, i0 + 1]
    app = out[:, :n_app]
    app[..., H.CTRL] = (1 - a) * w0[..., H.CTRL] + a * w1[..., H.CTRL]
    app[..., H.POS] = (1 - a) * w0[..., H.POS] + a * w1[..., H.POS]
    app[..., H.QUAT] = T.nlerp(w0[..., H.QUAT], w1[..., H.QUAT], a)
    last = w[:, -1]
    # close
    a = ((np.arange(n_close) + 1) / n_close)[None, :, None]
    cl = out[:, n_app : n_app + n_close]
    cl[..., H.CTRL] = (1 - a) * last[:, None, H.CTRL] + a * close_ctrl[:, None]
    cl[..., H.POS] = last[:, None, H.POS]
    cl[..., H.QUAT] = last[:, None, H.QUAT]
    # lift and hold
    x = (np.arange(n_lift) + 1) / n_lift
    rise = np.concatenate([x * x * (3 - 2 * x), np.ones(n_hold)]) * timing.lift_height
    lh = out[:, n_app + n_close :]
    lh[..., H.CTRL] = close_ctrl[:, None]
    lh[..., H.POS] = last[:, None, H.POS]
    lh[..., 22] += rise[None]
    lh[..., H.QUAT] = last[:, None, H.QUAT]
    return out


OUTCOME_SCHEMA = pa.schema(
    [
        ("scene_id", pa.string()),
        ("candidate_id", pa.int32()),
        ("outcome", pa.string()),
        ("success", pa.bool_()),
        ("table_collision", pa.bool_()),
        ("lift_gain_m", pa.float64()),  # object height gain at the end of the hold
        ("hold_trans_m", pa.float64()),  # object translation relative to the hand during the hold
        ("hold_rot_rad", pa.float64()),  # object rotation relative to the hand during the hold
        ("contacts_end", pa.int32()),  # hand-object contacts at the end
        ("sim_s", pa.float64()),
    ]
)


@dataclass
class RolloutResult:
    outcomes: pd.DataFrame
    state: np.ndarray | None  # (K, nstep, nstate) when kept
    sensordata: np.ndarray | None
    timestep: float


class Executor:
    """Runs candidate grasps in one scene with `mujoco.rollout` on `nthread` threads (a reusable thread pool)."""

    def __init__(self, nthread: int = 2, chunk: int = 16):
        self.nthread = max(1, int(nthread))
        self.chunk = chunk
        self._pool = mujoco.rollout.Rollout(nthread=self.nthread)
        self._datas: dict[int, list[mujoco.MjData]] = {}

    def close(self) -> None:
        self._pool.close()

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def datas(self, model: mujoco.MjModel) -> list[mujoco.MjData]:
        key = id(model)
        if key not in self._datas:
            self._datas = {key: [mujoco.MjData(model) for _ in range(self.nthread)]}
        return self._datas[key]

    def raw(self, model: mujoco.MjModel, init: np.ndarray, control: np.ndarray):
        """Bare `mujoco.rollout` call (what the benchmark compares against)."""
        return self._pool.rollout(model, self.datas(model), init, control, control_spec=H.CONTROL_SPEC)

    def run(
        self,
        scene: Scene,
        waypoints: np.ndarray,
        close_ctrl: np.ndarray,
        timing: Timing = Timing(),
        keep: int = 0,
        base_state: np.ndarray | None = None,
    ) -> RolloutResult:
        """Execute K candidates; keep the full trajectories of the first `keep` (for MCAP)."""
        m = scene.model
        waypoints = np.asarray(waypoints, float).reshape(-1, NWAYPOINTS, H.NWAYPOINT)
        close_ctrl = np.broadcast_to(np.asarray(close_ctrl, float), (len(waypoints), H.NCTRL))
        base = base_state if base_state is not None else settled_state(scene, timing)
        init = initial_states(scene, base, waypoints[:, 0])
        rows, kept_state, kept_sens = [], [], []
        for lo in range(0, len(waypoints), self.chunk):
            hi = min(lo + self.chunk, len(waypoints))
            ctrl = control_sequence(waypoints[lo:hi], close_ctrl[lo:hi], m.opt.timestep, timing)
            state, sens = self._pool.rollout(m, self.datas(m), init[lo:hi], ctrl, control_spec=H.CONTROL_SPEC)
            rows.append(evaluate(scene, init[lo:hi], state, sens, timing))
            if lo < keep:
                kept_state.append(state[: keep - lo])
                kept_sens.append(sens[: keep - lo])
        out = pd.concat(rows, ignore_index=True) if rows else pd.DataFrame(columns=OUTCOME_SCHEMA.names)
        out.insert(0, "candidate_id", np.arange(len(out), dtype=np.int32))
        out.insert(0, "scene_id", str(scene.row.get("scene_id", "")))
        return RolloutResult(
            out,
            np.concatenate(kept_state) if kept_state else None,
            np.concatenate(kept_sens) if kept_sens else None,
            m.opt.timestep,
        )


def settled_state(scene: Scene, timing: Timing = Timing()) -> np.ndarray:
    """The scene's initial state with the object settled for `timing.settle_s` (the hand parked out of reach)."""
    return initial_state(scene, settle_s=timing.settle_s)


def _layout(m: mujoco.MjModel) -> dict[str, slice]:
    """Offsets of time, qpos, qvel in an mjSTATE_FULLPHYSICS vector (TIME | QPOS | QVEL | ACT | HISTORY | PLUGIN)."""
    return {"time": slice(0, 1), "qpos": slice(1, 1 + m.nq), "qvel": slice(1 + m.nq, 1 + m.nq + m.nv)}


def initial_states(scene: Scene, base: np.ndarray, first_waypoints: np.ndarray) -> np.ndarray:
    """Per candidate: the settled scene with the hand at its first waypoint (pose and finger targets)."""
    m = scene.model
    lay = _layout(m)
    adr = int(m.jnt_qposadr[m.joint(H.ROOT_JOINT).id])
    jadr = np.array([m.jnt_qposadr[m.joint(H.PREFIX + j).id] for j in H.JOINTS]) + lay["qpos"].start
    init = np.repeat(base[None], len(first_waypoints), axis=0)
    q0 = lay["qpos"].start + adr
    init[:, q0 : q0 + 3] = first_waypoints[:, H.POS]
    quat = first_waypoints[:, H.QUAT]
    init[:, q0 + 3 : q0 + 7] = quat / np.linalg.norm(quat, axis=1, keepdims=True)
    init[:, jadr] = H.ctrl_to_joints(first_waypoints[:, H.CTRL])
    init[:, lay["qvel"]] = 0.0
    return init


def evaluate(scene: Scene, init: np.ndarray, state: np.ndarray, sens: np.ndarray, timing: Timing) -> pd.DataFrame:
    """Outcomes of a batch of rollouts from their states (K, nstep, nstate) and contact sensors (vectorised)."""
    m = scene.model
    lay = _layout(m)
    dt = m.opt.timestep
    k, nstep, _ = state.shape
    oq = lay["qpos"].start + scene.object_qpos
    hq = lay["qpos"].start + int(m.jnt_qposadr[m.joint(H.ROOT_JOINT).id])
    n_pre = int(round((timing.approach_s + timing.close_s) / dt))
    i_hold = nstep - int(round(timing.hold_s / dt)) - 1
    with np.errstate(all="ignore"):
        finite = np.isfinite(state).all(axis=(1, 2))
        t = state[:, :, 0]
        reset = (np.diff(t, axis=1) <= 0).any(axis=1)  # MuJoCo resets the data on a blow-up: time jumps back
        vel = np.abs(state[:, :, lay["qvel"]]).max(axis=(1, 2))
        unstable = ~finite | reset | ~(vel < 1e3)
        z0 = init[:, oq + 2]
        z_hold, z_end = state[:, i_hold, oq + 2], state[:, -1, oq + 2]
        need = timing.success_fraction * timing.lift_height
        success = (z_hold - z0 >= need) & (z_end - z0 >= need) & ~unstable
        # Object pose in the hand frame at the start and the end of the hold.
        rel = []
        for i in (i_hold, nstep - 1):
            hp, hqt = state[:, i, hq : hq + 3], state[:, i, hq + 3 : hq + 7]
            op, oqt = state[:, i, oq : oq + 3], state[:, i, oq + 3 : oq + 7]
            rh = T.quat_to_mat(np.nan_to_num(hqt, nan=1.0))
            rel.append((np.einsum("kji,kj->ki", rh, op - hp), T.quat_mul(T.quat_conj(hqt), oqt)))
        trans = np.linalg.norm(rel[1][0] - rel[0][0], axis=1)
        dq = T.quat_mul(T.quat_conj(rel[0][1]), rel[1][1])
        rot = 2 * np.arccos(np.clip(np.abs(dq[:, 0]) / np.maximum(np.linalg.norm(dq, axis=1), 1e-12), 0, 1))
    table = (sens[:, :n_pre, HAND_TABLE] > 0).any(axis=1)
    outcome = np.where(unstable, "unstable", np.where(success, "success", "failure"))
    return pd.DataFrame(
        {
            "outcome": outcome,
            "success": success,
            "table_collision": table,
            "lift_gain_m": np.where(unstable, np.nan, z_end - z0),
            "hold_trans_m": np.where(unstable, np.nan, trans),
            "hold_rot_rad": np.where(unstable, np.nan, rot),
            "contacts_end": sens[:, -1, HAND_OBJECT].astype(np.int32),
            "sim_s": np.full(k, nstep * dt),
        }
    )


# ----------------------------------------------------------------------------------------------
# MCAP trajectories
# ----------------------------------------------------------------------------------------------
JOINTS_SCHEMA = {
    "title": "pipeline.JointState",
    "type": "object",
    "properties": {
        "timestamp": {"type": "object"},
        "name": {"type": "array", "items": {"type": "string"}},
        "position": {"type": "array", "items": {"type": "number"}},
    },
}
CONTACTS_SCHEMA = {
    "title": "pipeline.Contacts",
    "type": "object",
    "properties": {
        "timestamp": {"type": "object"},
        "hand_object": {"type": "integer"},
        "hand_table": {"type": "integer"},
        "object_table": {"type": "integer"},
        "net_force": {"type": "array", "items": {"type": "number"}},
    },
}
GRASP_SCHEMA = {
    "title": "pipeline.Grasp",
    "type": "object",
    "properties": {"scene_id": {"type": "string"}, "candidate_id": {"type": "integer"}, "outcome": {"type": "string"}},
}


def log_trajectories(
    log, scene: Scene, result: RolloutResult, t0_ns: int = 0, rate_hz: float = 20.0, gap_s: float = 1.0
) -> int:
    """Append the kept trajectories of `result` to an open `pipeline.core.io.McapLog`, one grasp after another on the
    timeline; returns the log time after the last one.  Topics: /tf (Foxglove FrameTransform: world->wrist,
    world->object, world->wrist_target), /joints, /contacts, /grasp."""
    if result.state is None:
        return t0_ns
    m = scene.model
    lay = _layout(m)
    log.channel("/tf", "foxglove.FrameTransform", FRAME_TRANSFORM_SCHEMA)
    log.channel("/joints", "pipeline.JointState", JOINTS_SCHEMA)
    log.channel("/contacts", "pipeline.Contacts", CONTACTS_SCHEMA)
    log.channel("/grasp", "pipeline.Grasp", GRASP_SCHEMA)
    hq = lay["qpos"].start + int(m.jnt_qposadr[m.joint(H.ROOT_JOINT).id])
    oq = lay["qpos"].start + scene.object_qpos
    jq = lay["qpos"].start + np.array([m.jnt_qposadr[m.joint(H.PREFIX + j).id] for j in H.JOINTS])
    step = max(1, int(round(1.0 / (rate_hz * result.timestep))))
    t = t0_ns
    for k in range(len(result.state)):
        st, se = result.state[k], result.sensordata[k]
        row = result.outcomes.iloc[k]
        log.write(
            "/grasp",
            t,
            {
                "scene_id": str(row["scene_id"]),
                "candidate_id": int(row["candidate_id"]),
                "outcome": str(row["outcome"]),
            },
        )
        for i in range(0, len(st), step):
            ts = t + int(i * result.timestep * 1e9)
            s, sv = np.nan_to_num(st[i]), np.nan_to_num(se[i])
            log.write("/tf", ts, frame_transform(ts, "world", "wrist", s[hq : hq + 3], s[hq + 3 : hq + 7]))
            log.write("/tf", ts, frame_transform(ts, "world", "object", s[oq : oq + 3], s[oq + 3 : oq + 7]))
            log.write("/joints", ts, {"timestamp": foxglove_time(ts), "name": H.JOINTS, "position": s[jq]})
            log.write(
                "/contacts",
                ts,
                {
                    "timestamp": foxglove_time(ts),
                    "hand_table": int(sv[HAND_TABLE]),
                    "hand_object": int(sv[HAND_OBJECT]),
                    "net_force": sv[NET_FORCE],
                    "object_table": int(sv[OBJECT_TABLE]),
                },
            )
        t += int((len(st) * result.timestep + gap_s) * 1e9)
    return t


def timing_dict(t: Timing) -> dict[str, float]:
    return asdict(t)
