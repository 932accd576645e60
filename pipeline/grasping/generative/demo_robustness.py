"""A demonstration a user can repeat: an executed grasp re-run with the object re-placed by hand (thesis 5.2.5's ten
example grasps; docs/demonstration.md, "Robust to re-placement").

A person showing a grasp twice puts the object back within a few millimetres and degrees of where it stood, and a
demonstration that only works at one exact pose teaches GM a grasp at the edge of its success region (the contact
and hand-configuration models, Eq. 5.3-5.5, are learned around that one grip). The demonstrator therefore tests
its best qualifying grasps under such noise and prefers one that succeeds under it (`noise_success`); the
evaluation stage `demo_check` checks the recorded demonstrations the same way, with its own draw.

A trial moves the object by (dx, dy) ~ U(-`pos_noise_m`, +`pos_noise_m`) and turns it about the vertical through its
settled position by dyaw ~ U(-`yaw_noise_deg`, +`yaw_noise_deg`). It is run as the equivalent hand motion: the
grasp's waypoints moved by the inverse transform (`perturb_waypoints`). The table, gravity and the vertical lift
are unchanged by a horizontal translation and a turn about the vertical, so the hand-object motion is the same as
moving the object (and a utensil's cup with it), and one settled scene runs all trials in one batch.
"""

from __future__ import annotations

import math

import numpy as np

from pipeline.core import transforms as T
from pipeline.sim import hand as H
from pipeline.sim import rollout as R
from pipeline.sim import scenes as S


def perturb_waypoints(waypoints: np.ndarray, centre: np.ndarray, dxy: np.ndarray, dyaw: np.ndarray) -> np.ndarray:
    """(10, 27) waypoints -> (N, 10, 27): the hand motion relative to an object moved by `dxy` (N, 2) and turned by
    `dyaw` (N,) rad about the vertical through `centre` (3,): the inverse transform applied to the wrist,
    p' = Rz(-dyaw) (p - dxy - c) + c, q' = qz(-dyaw) q; finger targets unchanged."""
    w = np.asarray(waypoints, float).reshape(R.NWAYPOINTS, H.NWAYPOINT)
    n = len(dyaw)
    out = np.repeat(w[None], n, axis=0)
    c, s = np.cos(-dyaw), np.sin(-dyaw)
    p = out[..., H.POS] - np.asarray(centre, float)
    p[..., :2] -= np.asarray(dxy, float)[:, None, :]
    x, y = p[..., 0], p[..., 1]
    out[..., H.POS] = np.stack([c[:, None] * x - s[:, None] * y, s[:, None] * x + c[:, None] * y, p[..., 2]], -1)
    out[..., H.POS] += np.asarray(centre, float)
    qz = np.stack([T.yaw_quat(-a) for a in dyaw])
    out[..., H.QUAT] = T.quat_mul(np.repeat(qz[:, None], R.NWAYPOINTS, axis=1), w[None, :, H.QUAT])
    return out


def draw_noise(rng: np.random.Generator, trials: int, pos_noise_m: float, yaw_noise_deg: float):
    """(trials, 2) translations and (trials,) turns, uniform in the module docstring's ranges."""
    dxy = rng.uniform(-pos_noise_m, pos_noise_m, (trials, 2))
    dyaw = rng.uniform(-1.0, 1.0, trials) * math.radians(yaw_noise_deg)
    return dxy, dyaw


def noise_success(
    executor: R.Executor,
    scene: S.Scene,
    base: np.ndarray,
    centre: np.ndarray,
    waypoints: np.ndarray,
    close_ctrl: np.ndarray,
    timing: R.Timing,
    dxy: np.ndarray,
    dyaw: np.ndarray,
) -> np.ndarray:
    """(K,) share of the N noisy trials (`dxy` (N, 2), `dyaw` (N,)) in which each of K grasps (`waypoints`
    (K, 10, 27), `close_ctrl` (K, 20)) in the settled scene `base` succeeds, the object turned about `centre` (its
    settled position) (the executor's success, full length as the demonstrator runs it):
    every grasp sees the same N re-placements, so their shares are paired."""
    w = np.asarray(waypoints, float).reshape(-1, R.NWAYPOINTS, H.NWAYPOINT)
    k, n = len(w), len(dyaw)
    if k == 0 or n == 0:
        return np.ones(k)
    ws = np.concatenate([perturb_waypoints(wi, centre, dxy, dyaw) for wi in w])
    cs = np.repeat(np.asarray(close_ctrl, float).reshape(k, H.NCTRL), n, axis=0)
    ok = (executor.run(scene, ws, cs, timing, base_state=base).outcomes["outcome"] == "success").to_numpy()
    return ok.reshape(k, n).mean(axis=1)
