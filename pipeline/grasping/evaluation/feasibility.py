"""The paired trial's feasibility filter (thesis Section 5.6: candidates "which are not possible or safe for the robot
to perform are eliminated"), applied by `pipeline.grasping.evaluation.trial` before any candidate is executed.
Its settings are the config's `trial.feasibility` (`Feasibility`).

Feasibility (checked kinematically before execution, never by simulating): the hand's collision spheres
(`pipeline.grasping.generative.hand_geometry.HandGeometry`, the set GM's collision term uses) posed by forward kinematics
(`pipeline.sim.hand.HandFK`) at every waypoint of the approach, `substeps` interpolated poses between
waypoints, and the closing configuration at the last waypoint, must stay `table_clearance` above the table top
(z = 0); and every wrist position of the approach (the hand's mount, the forearm's base, about 45 cm behind the
fingertips) must lie in the arm's workspace, an axis-aligned box about the table centre (`workspace`, default
x, y in [-0.5, 0.5] m, z in [0, 0.9] m: what a 7-DoF arm beside a 1 x 1 m table reaches, as the real robot's did).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from pipeline.core import transforms as T
from pipeline.sim import candidates as K
from pipeline.sim import hand as H


@dataclass(frozen=True)
class Feasibility:
    """Config `trial.feasibility`; module docstring."""

    table_clearance: float = 0.0  # m above the table top every hand sphere must stay
    substeps: int = 3  # interpolated poses per waypoint segment
    workspace_lo: tuple[float, float, float] = (-0.5, -0.5, 0.0)
    workspace_hi: tuple[float, float, float] = (0.5, 0.5, 0.9)

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any]) -> Feasibility:
        ws = cfg.get("workspace", {})
        return cls(
            table_clearance=float(cfg.get("table_clearance", cls.table_clearance)),
            substeps=int(cfg.get("substeps", cls.substeps)),
            workspace_lo=tuple(ws.get("lo", cls.workspace_lo)),
            workspace_hi=tuple(ws.get("hi", cls.workspace_hi)),
        )


def approach_poses(waypoints: np.ndarray, close_ctrl: np.ndarray, substeps: int) -> tuple[np.ndarray, ...]:
    """(K, P, 3) wrist positions, (K, P, 4) quaternions, (K, P, 20) actuator targets along the approach: each
    waypoint, `substeps` poses between consecutive ones (linear; nlerp), and the closing configuration."""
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


def feasible(cands: pd.DataFrame, params: Feasibility = Feasibility(), geometry: Any = None) -> pd.DataFrame:
    """Per candidate: `feasible`, `table_margin_m` (lowest hand sphere above the table along the approach and at
    closing), `in_workspace`; vectorised over candidates and poses."""
    if geometry is None:
        from pipeline.grasping.generative.hand_geometry import hand_geometry

        geometry = hand_geometry()
    w, c = K.unpack(cands)
    if len(w) == 0:
        return pd.DataFrame({"feasible": [], "table_margin_m": [], "in_workspace": []})
    pos, quat, ctrl = approach_poses(w, c, params.substeps)
    k, p = pos.shape[:2]
    xpos, xmat = geometry.fk(
        pos.reshape(-1, 3), T.normalise(quat.reshape(-1, 4)), H.ctrl_to_joints(ctrl.reshape(-1, H.NCTRL))
    )
    body, centre, radius = geometry.sphere_body, geometry.sphere_centre, geometry.sphere_radius
    z = xpos[:, body, 2] + np.einsum("nsj,sj->ns", xmat[:, body, 2, :], centre)  # sphere centres' heights
    margin = (z - radius[None]).min(axis=1).reshape(k, p).min(axis=1)
    lo, hi = np.asarray(params.workspace_lo), np.asarray(params.workspace_hi)
    inside = ((pos >= lo) & (pos <= hi)).all(axis=(1, 2))
    return pd.DataFrame(
        {"feasible": (margin >= params.table_clearance) & inside, "table_margin_m": margin, "in_workspace": inside}
    )
