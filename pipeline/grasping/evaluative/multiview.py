"""Multi-view training pairs (beyond the thesis, which pairs each executed grasp with its one associated view,
5.3.3 step 5): each training grasp is also seen in K-1 other views of its scene, drawn without replacement by a
seeded rng. The outcome does not depend on the camera, so the extra rows carry the grasp's label; its grasp vector
is re-expressed in the other view's camera frame (dataset.grasp_vectors), and every row of the grasp weighs 1/K of
its weight, so each grasp's total loss weight is unchanged. K = 1 is the thesis's table, unchanged.

Only the `centre` crop (the thesis's middle crop): its camera frame is the view's, whereas the `object` crop's
origin depends on the uncropped image. EM-L's patches are not recomputed: the extra rows carry none (the column EXTRA
marks them) and EM-L trains on the one-view rows (`load_own_views`); so do the consumers of the training
split's rows other than EM1 / EM2's training (the diagnostics' grasp-type regression, the accuracy thresholds).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pyarrow as pa

from pipeline.core.formats import read_parquet
from pipeline.grasping.evaluative import dataset as DS

#: The column marking the rows added by `pair_views` (True) beside each grasp's own-view row (False).
EXTRA = "extra_view"
#: train.parquet with multi-view pairs: DATASET_SCHEMA and EXTRA (build_dataset writes it when train_views > 1).
PAIRED_SCHEMA = DS.DATASET_SCHEMA.append(pa.field(EXTRA, pa.bool_()))


def schema_of(grasps: pd.DataFrame) -> pa.Schema:
    """The schema a dataset table is written with: PAIRED_SCHEMA when it has the EXTRA column."""
    return PAIRED_SCHEMA if EXTRA in grasps else DS.DATASET_SCHEMA


def own_views(grasps: pd.DataFrame) -> pd.DataFrame:
    """The rows of each grasp in its own (assigned) view: the table without `pair_views`' extra rows, with each
    grasp's whole weight back (a table without EXTRA is returned as it is)."""
    if EXTRA not in grasps:
        return grasps
    extra = grasps[EXTRA].to_numpy(bool)
    key = ["scene_id", "candidate_id"]
    weight = grasps.groupby(key, sort=False)["weight"].transform("sum").to_numpy(np.float32)
    return grasps.assign(weight=weight)[~extra].drop(columns=EXTRA).reset_index(drop=True)


def load_own_views(grasps_path: str, views_path: str, part: str | None = None) -> DS.GraspData:
    """dataset.load_grasp_data of the `own_views` rows (EM-L: the extra rows carry no patch)."""
    g = read_parquet(grasps_path)
    g = own_views(g if part is None else g[g["part"] == part])
    v = read_parquet(views_path)
    size = int(v["image_size"].iloc[0]) if len(v) else 0
    used = pd.MultiIndex.from_frame(g[["scene_id", "view"]].astype({"view": np.int64}))
    v = v[pd.MultiIndex.from_frame(v[["scene_id", "view"]].astype({"view": np.int64})).isin(used)]
    return DS.grasp_data(g.reset_index(drop=True), v.reset_index(drop=True), size)


def draw_views(scene_id: np.ndarray, view: np.ndarray, scene_views: pd.DataFrame, k: int, rng) -> np.ndarray:
    """int (N, k-1): per grasp, k-1 views of its scene other than `view`, without replacement (-1 where the scene
    has fewer); `scene_views`: one row per (scene_id, view)."""
    n = len(scene_id)
    if k <= 1 or n == 0:
        return np.zeros((n, 0), np.int64)
    ids = np.sort(scene_views["view"].astype(np.int64).unique())
    avail = pd.crosstab(scene_views["scene_id"].astype(str), scene_views["view"].astype(np.int64)).reindex(
        columns=ids, fill_value=0
    )
    rowi = avail.index.get_indexer(pd.Index(np.asarray(scene_id).astype(str)))
    if (rowi < 0).any():
        raise ValueError(f"{int((rowi < 0).sum())} grasps' scenes have no views")
    ok = avail.to_numpy()[rowi] > 0
    ok &= ids[None, :] != np.asarray(view, np.int64)[:, None]
    keys = np.where(ok, rng.random((n, len(ids))), np.inf)  # a random order of each grasp's other views
    order = np.argsort(keys, axis=1, kind="stable")[:, : k - 1]
    picked = np.where(np.isfinite(np.take_along_axis(keys, order, axis=1)), ids[order], -1)
    return picked.astype(np.int64)


def pair_views(
    grasps: pd.DataFrame,
    candidates: pd.DataFrame,
    cams: pd.DataFrame,
    k: int,
    rng: np.random.Generator,
    part: str = "train",
    crop_mode: str = "centre",
) -> pd.DataFrame:
    """DATASET_SCHEMA rows with each `part` grasp also in k-1 other views (module docstring), plus the bool column
    EXTRA. `candidates`: scene_id, candidate_id, waypoints (MuJoCo control order); `cams`: scene_id, view, eye, quat
    of the scenes' views. Other parts are left as they are; k = 1 returns the rows (with EXTRA all False)."""
    if int(k) < 1:
        raise ValueError(f"train_views must be >= 1, got {k}")
    if int(k) > 1 and crop_mode != "centre":
        raise ValueError(f"train_views > 1 needs the centre crop, not {crop_mode!r} (module docstring)")
    g = grasps.reset_index(drop=True).assign(**{EXTRA: False})
    sel = np.flatnonzero((g["part"] == part).to_numpy())
    picked = draw_views(g["scene_id"].to_numpy()[sel], g["view"].to_numpy()[sel], cams, int(k), rng)
    src, col = np.nonzero(picked >= 0)
    if len(src) == 0:
        return g
    per = 1 + (picked >= 0).sum(axis=1)  # this grasp's rows: its own view and the extra ones
    g.loc[sel, "weight"] = (g["weight"].to_numpy()[sel] / per).astype(np.float32)
    extra = g.iloc[sel[src]].reset_index(drop=True)
    extra["view"] = picked[src, col].astype(np.int32)
    extra[EXTRA] = True
    m = extra[["scene_id", "candidate_id", "view"]].merge(
        candidates[["scene_id", "candidate_id", "waypoints"]], on=["scene_id", "candidate_id"], how="left"
    )
    m = m.merge(cams[["scene_id", "view", "eye", "quat"]], on=["scene_id", "view"], how="left", validate="many_to_one")
    if m["waypoints"].isna().any() or m["eye"].isna().any():
        raise ValueError("pair_views: a grasp without its candidate's waypoints or a view without its camera")
    wps, eye, quat = (np.stack(m[c].to_numpy()) for c in ("waypoints", "eye", "quat"))
    extra["grasp"] = list(DS.grasp_vectors(wps, eye, quat, extra["grasp_type_index"].to_numpy()))
    if "patch" in extra:
        extra["patch"] = None  # EM-L keeps its one-view rows (module docstring)
    out = pd.concat([g, extra], ignore_index=True)
    return out.sort_values(["scene_id", "candidate_id", EXTRA], kind="stable").reset_index(drop=True)
