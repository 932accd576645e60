"""The open-loop grasp executor (thesis Section 5.3.3 step 5 and its success criterion; Section 5.5 on collisions).

A candidate grasp is 10 waypoints of 27 numbers (pipeline.sim.hand: actuator targets | wrist position | wrist
quaternion, MuJoCo's `CTRL | MOCAP_POS | MOCAP_QUAT` control spec) plus the closing actuator targets.  It runs in the
scene's settled state (the object at rest in the pose the scenes table stores, the pose its views show): the hand is
put at waypoint 0, follows the waypoints (approach), closes the fingers, lifts by `lift_height` (1 m) and holds for
`hold_s` (2 s).  Because nothing depends on feedback, the whole control sequence is precomputed (`control_sequence`,
vectorised over candidates) and run in C by `mujoco.rollout` on all threads.

Outcomes (5.3.3: "lifted 1 m above the table and held there for 2 s ... if at any point the hand fails to grasp the
object or drops it, the grasp is a failure"):

- `success`: the object rose with the hand (height gain >= `success_fraction` x lift at the end of the lift and at
  the end of the hold) and stayed in the hand through the hold: in contact with hand links at every step of it
  (`hold_contact_frac` >= `min_hold_contact`) and never farther than `max_hold_slip` from its pose relative to the
  palm at the end of the lift (`hold_slip_m`);
- `failure`: any other grasp that left the object on the table (or in the cup);
- `dropped`: the object left the table (its frame fell below `drop_z`: knocked off, or lost beyond the table's
  edge); a floor 75 cm down (pipeline.sim.scenes.FLOOR_Z) stops it there.  A failed grasp; its motion columns are
  NaN, so averages of lift and slip stay meaningful;
- `unstable`: a simulator blow-up (NaN, a reset, absurd velocities), recorded, never a crash; not a grasp outcome.
- `invalid`: a candidate whose waypoints leave the hand's workspace (`WORKSPACE`: the wrist off the table's
  surroundings, below the table top, or NaN/zero quaternions): not executed (the hand stays parked; its row keeps
  its place), recorded, never a crash or a silent failure; not a grasp outcome (docs/robustness.md).

Statistics count a grasp (`counted`) unless it is unstable or invalid, touched the table (`table_collision`: any hand-table
contact from the placement at waypoint 0 through closing; Section 5.5 ignores such grasps) or started inside the
object (`start_contact`: hand-object contact with the hand placed at waypoint 0).  Success rate = success /
counted; `summarise` computes it, and every stage logs that one.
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
from pipeline.core.stats import wilson
from pipeline.sim import early_exit as EE
from pipeline.sim import hand as H
from pipeline.sim import sensors as SN
from pipeline.sim.scenes import Scene, initial_state
from pipeline.sim.sensors import HAND_OBJECT

OUTCOMES = ("success", "failure", "dropped", "unstable", "invalid")
NWAYPOINTS = 10
#: Where a wrist waypoint may be (m, world frame; the table is 1 m square with its top at z = 0, objects stand in
#: its middle 0.25 m, approaches start 0.15 m off them): x, y within 0.3 m of the table's edge, z from 5 cm below
#: the table top (the wrist of a grasp low on a flat object) to 1 m up. The lift adds its 1 m after the waypoints.
WORKSPACE = np.array([[-0.8, 0.8], [-0.8, 0.8], [-0.05, 1.0]])
#: Where `Executor.run` parks the hand of an invalid candidate (`scenes.initial_state`'s parked pose).
PARKED_POS, PARKED_QUAT = np.array([0.0, 0.0, 2.0]), np.array([1.0, 0.0, 0.0, 0.0])


def valid_waypoints(waypoints: np.ndarray, close_ctrl: np.ndarray) -> np.ndarray:
    """(K,) True where every waypoint is finite, its wrist inside `WORKSPACE` and its quaternion non-zero, and the
    closing targets are finite."""
    w = np.asarray(waypoints, float).reshape(-1, NWAYPOINTS, H.NWAYPOINT)
    c = np.broadcast_to(np.asarray(close_ctrl, float), (len(w), H.NCTRL))
    with np.errstate(invalid="ignore"):
        pos = w[..., H.POS]
        inside = ((pos >= WORKSPACE[:, 0]) & (pos <= WORKSPACE[:, 1])).all(axis=(1, 2))
        quat_ok = (np.linalg.norm(w[..., H.QUAT], axis=-1) > 1e-6).all(axis=1)
    return np.isfinite(w).all(axis=(1, 2)) & np.isfinite(c).all(axis=1) & inside & quat_ok


@dataclass(frozen=True)
class Timing:
    """Phases of a grasp (seconds) and the success criterion (config `sim.executor`).  5.3.3: lifted 1 m, held 2 s.

    Criterion defaults: `success_fraction` 0.9: the object rises at least 90 cm of the hand's 1 m (a firm grip
    settles by millimetres when the lift starts; 10 cm is already a slide through the fingers); `max_hold_slip`
    3 cm: a held object moves by millimetres relative to the palm (a held can: < 1 cm, tests/sim/test_rollout.py), so
    3 cm, about a finger's width, means it is sliding out; `min_hold_contact` 1.0: in contact with the hand at every
    step of the hold (held objects never lose it for a step); `drop_z` -0.1 m: the object's frame (at its base)
    10 cm below the table top is off the table."""

    approach_s: float = 1.5
    close_s: float = 0.5
    lift_s: float = 2.0
    hold_s: float = 2.0
    lift_height: float = 1.0
    success_fraction: float = 0.9
    max_hold_slip: float = 0.03
    min_hold_contact: float = 1.0
    drop_z: float = -0.1

    @property
    def total_s(self) -> float:
        return self.approach_s + self.close_s + self.lift_s + self.hold_s

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any]) -> Timing:
        return cls(**{k: float(v) for k, v in cfg.items() if k in cls.__dataclass_fields__})

    def steps(self, timestep: float) -> dict[str, int]:
        """Step counts of the phases, and the sensordata rows at the end of closing and of the lift."""
        n = {k: int(round(getattr(self, f"{k}_s") / timestep)) for k in ("approach", "close", "lift", "hold")}
        n["close_end"] = n["approach"] + n["close"]
        n["lift_end"] = n["close_end"] + n["lift"]
        return n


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
        ("outcome", pa.string()),  # success, failure, dropped, unstable
        ("success", pa.bool_()),
        ("counted", pa.bool_()),  # enters success statistics: not unstable, no table collision, no start contact
        ("table_collision", pa.bool_()),  # hand-table contact from the placement at waypoint 0 through closing
        ("start_contact", pa.bool_()),  # hand-object contact with the hand placed at waypoint 0
        ("lift_gain_m", pa.float64()),  # object height gain at the end of the hold (NaN: dropped, unstable)
        ("lift_slip_m", pa.float64()),  # object translation relative to the palm during the lift
        ("hold_slip_m", pa.float64()),  # largest object translation relative to the palm during the hold
        ("hold_trans_m", pa.float64()),  # object translation relative to the palm, start to end of the hold
        ("hold_rot_rad", pa.float64()),  # object rotation relative to the palm, start to end of the hold
        ("hold_contact_frac", pa.float64()),  # share of the hold's steps with hand-object contact
        ("contacts_end", pa.int32()),  # hand-object contacts at the end
        ("object_min_z_m", pa.float64()),  # lowest height of the object's frame (a dropped object's floor)
        ("sim_s", pa.float64()),  # simulated time: the whole grasp, or up to where it ended early
        ("ended", pa.string()),  # why it ended before its full length (EXIT_REASONS); "" = it ran to the end
        ("contacts_close", pa.int32()),  # hand-object contacts at the end of the closing
        ("approach_push_m", pa.float64()),  # object translation (world) from waypoint 0 to the approach's end
        ("close_push_m", pa.float64()),  # object translation (world) while the fingers close
        ("lift_end_gain_m", pa.float64()),  # object height gain at the end of the lift (NaN: dropped, unstable)
    ]
)


@dataclass
class RolloutResult:
    outcomes: pd.DataFrame
    # kept trajectories: (K, nstep, nstate) / (K, nstep, nsensordata); with early exit a list of K arrays, each as
    # long as its grasp ran
    state: np.ndarray | list[np.ndarray] | None
    sensordata: np.ndarray | list[np.ndarray] | None
    timestep: float


class Executor:
    """Runs candidate grasps in one scene with `mujoco.rollout` on `nthread` threads (a reusable thread pool)."""

    def __init__(self, nthread: int = 1, chunk: int = 16):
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
        early_exit: bool = False,
        check_s: float = 0.25,
    ) -> RolloutResult:
        """Execute K candidates; keep the full trajectories of the first `keep` (for MCAP).  With `early_exit` a
        grasp stops once its outcome is decided (`pipeline.sim.early_exit`; checks every `check_s` simulated
        seconds)."""
        m = scene.model
        waypoints = np.asarray(waypoints, float).reshape(-1, NWAYPOINTS, H.NWAYPOINT)
        close_ctrl = np.broadcast_to(np.asarray(close_ctrl, float), (len(waypoints), H.NCTRL))
        valid = valid_waypoints(waypoints, close_ctrl)
        if not valid.all():  # park the hand of the invalid ones; their rows become `invalid` below
            waypoints, close_ctrl = waypoints.copy(), close_ctrl.copy()
            parked = np.concatenate([H.OPEN, PARKED_POS, PARKED_QUAT])
            waypoints[~valid] = parked
            close_ctrl[~valid] = H.OPEN
        base = base_state if base_state is not None else settled_state(scene, timing)
        init = initial_states(scene, base, waypoints[:, 0])
        rows, kept_state, kept_sens = [], [], []
        for lo in range(0, len(waypoints), self.chunk):
            hi = min(lo + self.chunk, len(waypoints))
            ctrl = control_sequence(waypoints[lo:hi], close_ctrl[lo:hi], m.opt.timestep, timing)
            if early_exit:
                state, sens, end, table = self.run_until_decided(scene, init[lo:hi], ctrl, timing, check_s)
                rows.append(table)
                if lo < keep:
                    kept_state += [state[i, : end[i]] for i in range(min(keep - lo, hi - lo))]
                    kept_sens += [sens[i, : end[i]] for i in range(min(keep - lo, hi - lo))]
                continue
            state, sens = self._pool.rollout(m, self.datas(m), init[lo:hi], ctrl, control_spec=H.CONTROL_SPEC)
            rows.append(evaluate(scene, init[lo:hi], state, sens, timing))
            if lo < keep:
                kept_state.append(state[: keep - lo])
                kept_sens.append(sens[: keep - lo])
        out = pd.concat(rows, ignore_index=True) if rows else pd.DataFrame(columns=OUTCOME_SCHEMA.names[2:])
        if not valid.all():
            mark_invalid(out, ~valid)
        out.insert(0, "candidate_id", np.arange(len(out), dtype=np.int32))
        out.insert(0, "scene_id", str(scene.row.get("scene_id", "")))
        if early_exit:
            return RolloutResult(out, kept_state or None, kept_sens or None, m.opt.timestep)
        return RolloutResult(
            out,
            np.concatenate(kept_state) if kept_state else None,
            np.concatenate(kept_sens) if kept_sens else None,
            m.opt.timestep,
        )

    def run_until_decided(
        self, scene: Scene, init: np.ndarray, ctrl: np.ndarray, timing: Timing, check_s: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, pd.DataFrame]:
        """Roll out (K, nstep, 27) controls in segments of `check_s` from the end of the closing, continuing only
        the grasps whose outcome is not yet decided (`pipeline.sim.early_exit`); each segment starts from the state
        the last one ended in.  Returns states and sensordata (rows past a grasp's end NaN), each grasp's step count
        and `evaluate`'s table (+ `ended`)."""
        m, dt = scene.model, scene.model.opt.timestep
        k, nstep, _ = ctrl.shape
        n = timing.steps(dt)
        lay = state_layout(m)
        nstate = mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_FULLPHYSICS.value)
        state, sens = np.full((k, nstep, nstate), np.nan), np.full((k, nstep, m.nsensordata), np.nan)
        z0 = init[:, lay["qpos"].start + scene.object_qpos + 2]
        dof = lay["qvel"].start + int(m.body_dofadr[scene.object_body])
        obj_vel = slice(dof, dof + 6)  # the object's free joint: linear, then angular velocity
        need = timing.success_fraction * timing.lift_height
        window = max(1, int(round(EE.REST_WINDOW_S / dt)))
        step = max(1, int(round(check_s / dt)))
        bounds = [*range(min(n["close_end"] + 1, nstep), nstep, step), nstep]
        end, active, unstable = np.full(k, nstep), np.arange(k), np.zeros(k, bool)
        parts, a = [], 0
        for b in bounds:
            x0 = init[active] if a == 0 else state[active, a - 1]
            st, se = self._pool.rollout(m, self.datas(m), np.ascontiguousarray(x0),
                                        np.ascontiguousarray(ctrl[active, a:b]), control_spec=H.CONTROL_SPEC)  # fmt: skip
            state[active, a:b], sens[active, a:b] = st, se
            unstable[active] |= EE.segment_unstable(st, se, lay["qvel"], x0[:, 0])
            if b == nstep:
                break
            recent, qvel = sens[active, b - min(window, b) : b], state[active, b - 1, obj_vel]
            stop = unstable[active] | EE.at_rest_out_of_hand(recent, qvel, z0[active], need, dt)
            if stop.any():
                done = active[stop]
                why = EE.reason(sens[done], b, n, z0[done], need)
                cols = EE.ended_columns(sens[done], state[done, b - 1, lay["qpos"].start + scene.object_qpos + 2], b,
                                        z0[done], unstable[done], why, n, timing.drop_z, dt)  # fmt: skip
                parts.append(cols.set_index(done))
                end[done], active = b, active[~stop]
            if not len(active):
                break
            a = b
        if len(active):
            parts.append(evaluate(scene, init[active], state[active], sens[active], timing).set_index(active))
        return state, sens, end, pd.concat(parts).sort_index().reset_index(drop=True)


def exit_settings(executor: Mapping[str, Any]) -> dict[str, Any]:
    """`Executor.run`'s early-exit arguments from a validated `sim.executor` config section (the schema's defaults
    filled in: early exit on).  `Executor.run` itself runs full length unless told, as the demonstrator needs."""
    return {"early_exit": bool(executor["early_exit"]), "check_s": float(executor["check_s"])}


def mark_invalid(outcomes: pd.DataFrame, invalid: np.ndarray) -> None:
    """Rows of candidates that were not executed (`valid_waypoints`): outcome `invalid`, not counted, no motion."""
    outcomes.loc[invalid, "outcome"] = "invalid"
    outcomes.loc[invalid, ["success", "counted", "table_collision", "start_contact"]] = False
    motion = ["lift_gain_m", "lift_slip_m", "hold_slip_m", "hold_trans_m", "hold_rot_rad", "hold_contact_frac",
              "object_min_z_m", "approach_push_m", "close_push_m", "lift_end_gain_m"]  # fmt: skip
    outcomes.loc[invalid, motion] = np.nan
    outcomes.loc[invalid, ["contacts_end", "contacts_close"]] = 0


def settled_state(scene: Scene, timing: Timing | None = None) -> np.ndarray:
    """The scene's initial state: the object at rest in the row's settled pose (`scenes.settled_qpos`), the hand
    parked out of reach.  (`timing` is accepted for old callers; settling happens once, in sample_scenes.)"""
    del timing
    return initial_state(scene)


def state_layout(m: mujoco.MjModel) -> dict[str, slice]:
    """Offsets of time, qpos, qvel in an mjSTATE_FULLPHYSICS vector (TIME | QPOS | QVEL | ACT | HISTORY | PLUGIN), as
    the executor stores states."""
    return {"time": slice(0, 1), "qpos": slice(1, 1 + m.nq), "qvel": slice(1 + m.nq, 1 + m.nq + m.nv)}


def initial_states(scene: Scene, base: np.ndarray, first_waypoints: np.ndarray) -> np.ndarray:
    """Per candidate: the settled scene with the hand at its first waypoint (pose and finger targets)."""
    m = scene.model
    lay = state_layout(m)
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


def _relative_to_palm(sens: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Object position (..., 3) and orientation (..., 4) in the palm frame, from sensordata rows (..., nsensordata)."""
    pp, pq = sens[..., SN.PALM_POS], sens[..., SN.PALM_QUAT]
    op, oq = sens[..., SN.OBJECT_POS], sens[..., SN.OBJECT_QUAT]
    rp = T.quat_to_mat(np.where(np.isfinite(pq).all(-1, keepdims=True), pq, [1.0, 0, 0, 0]))
    return np.einsum("...ji,...j->...i", rp, op - pp), T.quat_mul(T.quat_conj(pq), oq)


def evaluate(scene: Scene, init: np.ndarray, state: np.ndarray, sens: np.ndarray, timing: Timing) -> pd.DataFrame:
    """Outcomes of a batch of rollouts from their states (K, nstep, nstate) and sensors (K, nstep, nsensordata;
    row t = the state before step t, so row 0 is the hand placed at waypoint 0), vectorised."""
    m = scene.model
    lay = state_layout(m)
    k, nstep, _ = state.shape
    n = timing.steps(m.opt.timestep)
    i_close, i_lift = min(n["close_end"], nstep - 1), min(n["lift_end"], nstep - 1)
    with np.errstate(all="ignore"):
        finite = np.isfinite(state).all(axis=(1, 2)) & np.isfinite(sens).all(axis=(1, 2))
        t = state[:, :, 0]
        reset = (np.diff(t, axis=1) <= 0).any(axis=1)  # MuJoCo resets the data on a blow-up: time jumps back
        vel = np.abs(state[:, :, lay["qvel"]]).max(axis=(1, 2))
        unstable = ~finite | reset | ~(vel < 1e3)
        oz = lay["qpos"].start + scene.object_qpos + 2
        z = sens[:, :, SN.OBJECT_POS][..., 2]
        z0 = init[:, oz]
        z_min = np.minimum(z.min(axis=1), state[:, -1, oz])  # the whole rollout, its last state included
        dropped = ~unstable & (z_min < timing.drop_z)
        # The object relative to the palm: closing end, lift end, every step of the hold.
        rel_p, rel_q = _relative_to_palm(sens[:, i_close:])
        p_close, p_lift = rel_p[:, 0], rel_p[:, i_lift - i_close]
        hold_p, hold_q = rel_p[:, i_lift - i_close :], rel_q[:, i_lift - i_close :]
        lift_slip = np.linalg.norm(p_lift - p_close, axis=1)
        hold_slip = np.linalg.norm(hold_p - p_lift[:, None], axis=2).max(axis=1)
        hold_trans = np.linalg.norm(hold_p[:, -1] - hold_p[:, 0], axis=1)
        dq = T.quat_mul(T.quat_conj(hold_q[:, 0]), hold_q[:, -1])
        hold_rot = 2 * np.arccos(np.clip(np.abs(dq[:, 0]) / np.maximum(np.linalg.norm(dq, axis=1), 1e-12), 0, 1))
        in_hand = sens[:, i_lift:, HAND_OBJECT] > 0
        contact_frac = in_hand.mean(axis=1)
        need = timing.success_fraction * timing.lift_height
        gain_lift, gain_end = z[:, i_lift] - z0, z[:, -1] - z0
        success = (
            ~unstable
            & ~dropped
            & (gain_lift >= need)
            & (gain_end >= need)
            & (contact_frac >= timing.min_hold_contact)
            & (hold_slip <= timing.max_hold_slip)
        )
    table, start = SN.invalid_contacts(sens, i_close)
    outcome = np.where(unstable, "unstable", np.where(dropped, "dropped", np.where(success, "success", "failure")))
    gone = unstable | dropped

    def motion(x: np.ndarray) -> np.ndarray:
        return np.where(gone, np.nan, x)

    return pd.DataFrame(
        {
            "outcome": outcome,
            "success": success,
            "counted": ~unstable & ~table & ~start,
            "table_collision": table,
            "start_contact": start,
            "lift_gain_m": motion(gain_end),
            "lift_slip_m": motion(lift_slip),
            "hold_slip_m": motion(hold_slip),
            "hold_trans_m": motion(hold_trans),
            "hold_rot_rad": motion(hold_rot),
            "hold_contact_frac": np.where(unstable, np.nan, contact_frac),
            "contacts_end": np.nan_to_num(sens[:, -1, HAND_OBJECT]).astype(np.int32),
            "object_min_z_m": np.where(unstable, np.nan, z_min),
            "sim_s": np.full(k, nstep * m.opt.timestep),
            "ended": np.full(k, "", dtype=object),
            **EE.closing_columns(sens, n),
            "lift_end_gain_m": motion(gain_lift),
        }
    )


def summarise(outcomes: pd.DataFrame) -> dict[str, Any]:
    """The success statistics every stage reports (Section 5.5: grasps that touch the table are ignored): counts
    per outcome over all rollouts, and over the counted ones (no table collision, no contact at waypoint 0, not
    unstable) the success rate with its 95 % Wilson interval."""
    o = outcomes
    counted = o[o["counted"].astype(bool)] if len(o) else o
    n, s = len(counted), int(counted["success"].sum()) if len(counted) else 0
    lo, hi = wilson(s, n)
    return {
        "rollouts": len(o),
        "outcomes": {k: int((o["outcome"] == k).sum()) for k in OUTCOMES} if len(o) else dict.fromkeys(OUTCOMES, 0),
        "table_collisions": int(o["table_collision"].sum()) if len(o) else 0,
        "start_contacts": int(o["start_contact"].sum()) if len(o) else 0,
        "counted": n,
        "successes": s,
        "success_rate": s / n if n else float("nan"),
        "wilson95": [lo, hi],
    }


def timing_dict(t: Timing) -> dict[str, float]:
    return asdict(t)
