"""Early exit: a grasp ends once the success rule of Section 5.3.3 can no longer change its outcome.

After the closing, a grasp may end when the object lies still, out of the hand, below the success height
(`success_fraction` x `lift_height` above where it stood).  The hand then only rises away from it (lift) or holds
still above it (hold), so nothing lifts it again: it is not a success; and whether it is a `failure` or `dropped`
is fixed too, since an object at rest stays where it lies.  A simulator blow-up ends a grasp at once (`unstable`).
`pipeline.sim.rollout.Executor.run(early_exit=True)` checks every `check_s` simulated seconds from the end of the
closing; "still" and "out of the hand" are judged over the last `REST_WINDOW_S`.

Why it ended (`ended`): `empty_hand`, no hand-object contact at the end of the closing (5.3.3's "fails to grasp");
`not_lifted`, in the hand at the closing but left behind in the lift or below the success height at its end;
`lost_in_hold`, lost during the hold; `unstable`.  "" = the grasp ran its full length.

The outcome columns of a grasp that ended: outcome, success, counted, table_collision and start_contact exactly as
the full run gives them (the last two are decided by the end of the closing); lift_gain_m and object_min_z_m where
the object lies (it stays there); contacts_end 0 (the hand has left it); hold_contact_frac the hold's steps in contact
so far over the hold's length (none follow); sim_s the simulated time up to the end; the palm-relative columns
(lift_slip_m, hold_slip_m, hold_trans_m, hold_rot_rad), which would only measure the hand rising away from an object
at rest, NaN; the closing's columns (`closing_columns`: contacts_close, approach_push_m, close_push_m) exactly as the
full run gives them (a grasp ends after its closing); lift_end_gain_m the full run's, or where the object lies if
it ended before the lift's end.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from pipeline.sim import sensors as SN

EXIT_REASONS = ("", "empty_hand", "not_lifted", "lost_in_hold", "unstable")
#: The window over which the object must be out of the hand and still (s), and the speed below which it is still
#: (m/s): 1 mm in 0.1 s.  A resting object moves by micrometres a step; a rolling or falling one by centimetres.
REST_WINDOW_S = 0.1
REST_SPEED = 0.01
#: rad/s: an object at rest turns by a fraction of a degree a second.
REST_SPIN = 0.1
#: Joint speeds above this (rad/s or m/s) are a blow-up (as in `rollout.evaluate`).
MAX_SPEED = 1e3


def closing_columns(sens: np.ndarray, steps: dict[str, int]) -> dict[str, np.ndarray]:
    """The closing's record, from sensordata rows (K, >= close_end + 1, nsensordata): hand-object contacts at the
    end of the closing (`contacts_close`; 5.3.3's "fails to grasp" when 0), and how far the object's frame moved
    during the approach (`approach_push_m`, waypoint 0 to the approach's end) and while the fingers closed
    (`close_push_m`).  Read-only: it changes no outcome."""
    last = sens.shape[1] - 1  # a rollout shorter than the phases (tests) reads its last row
    i_app, i_close = min(steps["approach"], last), min(steps["close_end"], last)
    pos = sens[:, [0, i_app, i_close], SN.OBJECT_POS]
    with np.errstate(invalid="ignore"):
        return {
            "contacts_close": np.nan_to_num(sens[:, i_close, SN.HAND_OBJECT]).astype(np.int32),
            "approach_push_m": np.linalg.norm(pos[:, 1] - pos[:, 0], axis=1),
            "close_push_m": np.linalg.norm(pos[:, 2] - pos[:, 1], axis=1),
        }


def segment_unstable(state: np.ndarray, sens: np.ndarray, qvel: slice, t_prev: np.ndarray) -> np.ndarray:
    """(K,) True where a segment of rollouts (K, n, nstate) / (K, n, nsensordata) blew up: non-finite values,
    MuJoCo's reset (time not increasing, also across from `t_prev`, the time before the segment) or absurd
    velocities (`rollout.evaluate`'s test, applied segment by segment)."""
    with np.errstate(invalid="ignore"):
        finite = np.isfinite(state).all(axis=(1, 2)) & np.isfinite(sens).all(axis=(1, 2))
        t = np.concatenate([t_prev[:, None], state[:, :, 0]], axis=1)
        reset = (np.diff(t, axis=1) <= 0).any(axis=1)
        fast = ~(np.abs(state[:, :, qvel]).max(axis=(1, 2)) < MAX_SPEED)
    return ~finite | reset | fast


def at_rest_out_of_hand(w: np.ndarray, qvel: np.ndarray, z0: np.ndarray, need: float, dt: float) -> np.ndarray:
    """(K,) True where, over the sensordata rows `w` (K, window, nsensordata), the object touched no hand link, moved
    less than `REST_SPEED`, and lies below the success height (`need` above its start `z0`); and its velocity now,
    `qvel` (K, 6: its free joint's linear | angular), is below `REST_SPEED` and `REST_SPIN` (a bottle that starts to
    tip or roll barely moves its frame at first)."""
    window = w.shape[1]
    out = (w[:, :, SN.HAND_OBJECT] == 0).all(axis=1)
    pos = w[:, :, SN.OBJECT_POS]
    with np.errstate(invalid="ignore"):
        moving = ~(np.linalg.norm(qvel[:, :3], axis=1) < REST_SPEED) | ~(
            np.linalg.norm(qvel[:, 3:], axis=1) < REST_SPIN
        )
    still = (np.linalg.norm(pos[:, -1] - pos[:, 0], axis=1) <= REST_SPEED * window * dt) & ~moving
    low = pos[:, -1, 2] - z0 < need
    return out & still & low


def reason(sens: np.ndarray, b: int, steps: dict[str, int], z0: np.ndarray, need: float) -> np.ndarray:
    """(K,) why grasps that are decided at row `b` ended (`EXIT_REASONS`), from the contact at the end of the closing
    and the phase."""
    empty = sens[:, steps["close_end"], SN.HAND_OBJECT] == 0
    if b <= steps["lift_end"]:
        return np.where(empty, "empty_hand", "not_lifted").astype(object)
    low_at_lift = sens[:, steps["lift_end"], SN.OBJECT_POS][:, 2] - z0 < need
    return np.where(empty, "empty_hand", np.where(low_at_lift, "not_lifted", "lost_in_hold")).astype(object)


def ended_columns(
    sens: np.ndarray,
    last_z: np.ndarray,
    b: int,
    z0: np.ndarray,
    unstable: np.ndarray,
    why: np.ndarray,
    steps: dict[str, int],
    drop_z: float,
    dt: float,
) -> pd.DataFrame:
    """`rollout.evaluate`'s columns for grasps that ended after `b` steps (sensordata rows [0, b), `last_z` the
    object's height in the last state), as the module docstring states them."""
    k = len(sens)
    i_close, i_lift = steps["close_end"], steps["lift_end"]
    with np.errstate(invalid="ignore"):
        z = sens[:, :b, SN.OBJECT_POS][..., 2]
        z_min = np.minimum(np.nanmin(np.where(np.isfinite(z), z, np.inf), axis=1), last_z)
        dropped = ~unstable & (z_min < drop_z)
        table, start = SN.invalid_contacts(sens[:, :b], i_close)
        n_hold = steps["hold"]  # rows i_lift .. nstep - 1 of the full run
        held = (sens[:, i_lift:b, SN.HAND_OBJECT] > 0).sum(axis=1) if b > i_lift else np.zeros(k)
    gone = unstable | dropped
    nan = np.full(k, np.nan)
    return pd.DataFrame(
        {
            "outcome": np.where(unstable, "unstable", np.where(dropped, "dropped", "failure")),
            "success": np.zeros(k, bool),
            "counted": ~unstable & ~table & ~start,
            "table_collision": table,
            "start_contact": start,
            "lift_gain_m": np.where(gone, np.nan, last_z - z0),
            "lift_slip_m": nan,
            "hold_slip_m": nan,
            "hold_trans_m": nan,
            "hold_rot_rad": nan,
            "hold_contact_frac": np.where(unstable, np.nan, held / n_hold),
            "contacts_end": np.zeros(k, np.int32),
            "object_min_z_m": np.where(unstable, np.nan, z_min),
            "sim_s": np.full(k, b * dt),
            "ended": np.where(unstable, "unstable", why).astype(object),
            **closing_columns(sens, steps),
            # the lift's end: the object lies where it stopped when the grasp ended before it
            "lift_end_gain_m": np.where(gone, np.nan, (z[:, i_lift] if b > i_lift else last_z) - z0),
        }
    )
