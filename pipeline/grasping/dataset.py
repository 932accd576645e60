"""The evaluative networks' grasp dataset (thesis 5.3, 5.5): executed grasps joined with the views they are seen in.

`GraspData` is the in-memory form every consumer (training, prediction, the paired trial) reads: the colourised
views once each, and per grasp an index into them, so a scene's 20 views are stored once however many grasps it has.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

WAYPOINT_DIM = 27  # wrist position 3, wrist quaternion 4, 20 finger/wrist targets (5.3)
NWAYPOINTS = 10
NTYPES = 10
GRASP_DIM = NWAYPOINTS * WAYPOINT_DIM + NTYPES  # 280: the grasp vector of 5.3


@dataclass
class GraspData:
    """One split of the evaluative dataset as arrays; `rows` is aligned with the per-grasp arrays."""

    images: np.ndarray  # uint8 (V, S, S, 3): colourised views (depth, mean curvature, Gaussian curvature; 5.3)
    view_class: np.ndarray  # int64 (V,): class index of the object each view sees (backbone pretraining)
    view_index: np.ndarray  # int64 (N,): the row of `images` each grasp is associated with
    grasp: np.ndarray  # float32 (N, GRASP_DIM): 10 x 27 waypoints in that view's camera frame + one-hot type
    label: np.ndarray  # int64 (N,): 1 success, 0 failure
    weight: np.ndarray  # float32 (N,): loss weight per grasp (class balancing; all 1 when balanced by subsampling)
    rows: pd.DataFrame  # scene_id, candidate_id, view, object_id, class_name, grasp_type_index, ...

    def __len__(self) -> int:
        return len(self.label)

    def __post_init__(self) -> None:
        n, v = len(self.label), len(self.images)
        if not (len(self.view_index) == len(self.grasp) == len(self.weight) == len(self.rows) == n):
            raise ValueError("GraspData: per-grasp arrays and rows differ in length")
        if len(self.view_class) != v:
            raise ValueError("GraspData: view_class and images differ in length")
        if n and (self.view_index.min() < 0 or self.view_index.max() >= v):
            raise ValueError("GraspData: view_index points outside images")
        if self.grasp.ndim != 2 or (n and self.grasp.shape[1] != GRASP_DIM):
            raise ValueError(f"GraspData: grasp vectors must be (N, {GRASP_DIM}), got {self.grasp.shape}")
