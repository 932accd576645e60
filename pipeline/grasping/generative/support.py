"""The support plane against the hand's whole path (thesis 5.3.3 and 5.5: a grasp whose hand touches the virtual
table at any time is ignored): the lowest point of the hand's collision spheres (`HandGeometry`, the spheres the
collision term of Eq. 5.8 uses) at every waypoint of a candidate (and interpolated poses between them), with their
finger targets, and at the grip with the closing targets (the extra closing waypoint of 5.3.3, which the fingers reach wherever no object
stops them).

The objective's table term (`objective.Objective`) sees the table only at the grip and, along the approach, only for
the palm, wrist and forearm; the open fingers on the approach and the squeezed fingers after the grip go unchecked,
so on low, wide or round objects the fingertips reach into the table.  `support_clearance` measures all of it once
per survivor, after annealing; generation leaves a candidate whose clearance is below `table_clearance` out of the
5.2.5 selection (`table_check` = "path"), as it already leaves out those that dip `table_drop` below the table.

The plane is the table top, z = 0 in the world frame the reference cloud is given in: known from the calibrated
camera pose, as the original generator takes its workspace bounds from its configuration (notes).
"""

from __future__ import annotations

import numpy as np

from pipeline.core import transforms as T
from pipeline.grasping.generative import jit as JT
from pipeline.grasping.generative.hand_geometry import HandGeometry
from pipeline.sim import hand as H

#: `table_check` values: "grip" (the objective's table term and `table_drop` only), "path" (also `support_clearance`
#: over every waypoint, interpolated poses between them and the closing targets).
TABLE_CHECKS = ("grip", "path")


def path_poses(waypoints: np.ndarray, close_ctrl: np.ndarray, substeps: int) -> tuple[np.ndarray, ...]:
    """(K, P, 3) wrist positions, (K, P, 4) quaternions, (K, P, 20) actuator targets along the path: each
    waypoint, `substeps` poses between consecutive ones (linear; nlerp), and the closing configuration at the last
    waypoint's pose."""
    w = np.asarray(waypoints, float)
    a = (np.arange(substeps + 1) / (substeps + 1))[None, None, :, None]
    w0, w1 = w[:, :-1, None], w[:, 1:, None]
    pos = ((1 - a) * w0[..., H.POS] + a * w1[..., H.POS]).reshape(len(w), -1, 3)
    quat = T.nlerp(w0[..., H.QUAT], w1[..., H.QUAT], a).reshape(len(w), -1, 4)
    ctrl = ((1 - a) * w0[..., H.CTRL] + a * w1[..., H.CTRL]).reshape(len(w), -1, H.NCTRL)
    last = w[:, -1:]
    pos = np.concatenate([pos, last[..., H.POS], last[..., H.POS]], axis=1)
    quat = np.concatenate([quat, last[..., H.QUAT], last[..., H.QUAT]], axis=1)
    ctrl = np.concatenate([ctrl, last[..., H.CTRL], np.asarray(close_ctrl, float)[:, None]], axis=1)
    return pos, quat, ctrl


def lowest_sphere(
    geometry: HandGeometry, pos: np.ndarray, quat: np.ndarray, ctrl: np.ndarray, chunk: int = 4096, jit: bool = False
):
    """(n,) the lowest sphere bottom (z - radius, world) of the hand at n poses (wrist pos, quat, actuator targets),
    in memory-bounded chunks; `jit`: the compiled forward kinematics (`pipeline.grasping.generative.jit`)."""
    body, centre, radius = geometry.sphere_body, geometry.sphere_centre, geometry.sphere_radius
    out = np.empty(len(pos))
    for a in range(0, len(pos), chunk):
        sl = slice(a, a + chunk)
        if jit:
            xpos, xmat = JT.hand_fk(geometry, pos[sl], T.normalise(quat[sl]), ctrl[sl])
        else:
            xpos, xmat = geometry.fk(pos[sl], T.normalise(quat[sl]), H.ctrl_to_joints(ctrl[sl]))
        z = xpos[:, body, 2] + np.einsum("nsj,sj->ns", xmat[:, body, 2, :], centre)  # sphere centres' heights
        out[sl] = np.min(z - radius[None], axis=1)
    return out


def support_clearance(
    geometry: HandGeometry,
    waypoints: np.ndarray,
    close_ctrl: np.ndarray,
    plane_z: float = 0.0,
    substeps: int = 3,
    jit: bool = False,
) -> np.ndarray:
    """(n,) the smallest height of the hand above the support plane z = `plane_z` along the whole path
    (`path_poses`; negative: the hand penetrates the plane somewhere)."""
    if len(waypoints) == 0:
        return np.zeros(0)
    pos, quat, ctrl = path_poses(waypoints, close_ctrl, substeps)
    k, p = pos.shape[:2]
    low = lowest_sphere(geometry, pos.reshape(-1, 3), quat.reshape(-1, 4), ctrl.reshape(-1, H.NCTRL), jit=jit)
    return low.reshape(k, p).min(axis=1) - plane_z


__all__ = ["TABLE_CHECKS", "lowest_sphere", "path_poses", "support_clearance"]
