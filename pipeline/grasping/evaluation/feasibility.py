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

from pipeline.grasping.generative import support as SP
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


def feasible(cands: pd.DataFrame, params: Feasibility = Feasibility(), geometry: Any = None) -> pd.DataFrame:
    """Per candidate: `feasible`, `table_margin_m` (lowest hand sphere above the table along the approach and at
    closing), `in_workspace`; vectorised over candidates and poses."""
    if geometry is None:
        from pipeline.grasping.generative.hand_geometry import hand_geometry

        geometry = hand_geometry()
    w, c = K.unpack(cands)
    if len(w) == 0:
        return pd.DataFrame({"feasible": [], "table_margin_m": [], "in_workspace": []})
    margin = SP.support_clearance(geometry, w, c, substeps=params.substeps)
    pos = np.asarray(w, float)[..., H.POS]  # the waypoints alone: the box is convex and the path linear between them
    lo, hi = np.asarray(params.workspace_lo), np.asarray(params.workspace_hi)
    inside = ((pos >= lo) & (pos <= hi)).all(axis=(1, 2))
    return pd.DataFrame(
        {"feasible": (margin >= params.table_clearance) & inside, "table_margin_m": margin, "in_workspace": inside}
    )
