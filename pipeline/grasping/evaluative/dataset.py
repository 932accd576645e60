"""The evaluative networks' grasp dataset (thesis 5.3, 5.3.3, 5.5): executed grasps joined with the views they are
seen in.

`GraspData` is the in-memory form every consumer (training, prediction, the paired trial) reads: the colourised
views once each, and per grasp an index into them, so a scene's 20 views are stored once however many grasps it has.

On disk (`build_dataset[split]`, results/grasping/dataset/):
- `{split}.parquet` (DATASET_SCHEMA): one row per kept executed grasp: the 280-number grasp vector of 5.3 (10
  waypoints x 27 in the thesis's order -- wrist position 3, wrist quaternion 4, 20 actuator targets -- expressed in
  the frame of the grasp's associated view's camera, then the 10-way one-hot grasp type), the label (success), its
  loss weight, its `part` (train / val for the training scenes, test) and EM-L's patch (patches.py).
- `{split}_views.parquet` (DATASET_VIEW_SCHEMA): every view of the split's scenes once, the colourised image
  (depth, mean curvature, Gaussian curvature) resized to `evaluative.image_size`, with the object's class index
  (the backbone pretraining target). `load_grasp_data(grasps, views)` joins them by (scene_id, view).

Exclusions (5.5: "The grasps which result in collisions with the table are ignored"): a grasp is kept when the
rollout `counted` it (no table collision, no hand-object contact at waypoint 0, not unstable) and the object was not
`dropped` off the table; the others are counted by reason in `exclusion_counts`.

Camera frame (5.3.3 step 5; pipeline.sim.camera): the view row's `eye` and `quat` are the camera-to-world pose
(MuJoCo/OpenGL: the camera looks along -z, y is image up). A wrist position p goes to R^T (p - eye), a wrist
quaternion q to conj(q_cam) * q, with w >= 0 (q and -q are one rotation; one sign keeps the network's input a
function of the pose); actuator targets are joint space and unchanged.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa

from pipeline.core import transforms as T
from pipeline.core.formats import read_parquet
from pipeline.grasping.evaluative import inputs as INP
from pipeline.grasping.evaluative import patches as PT
from pipeline.grasping.generative.grasp_types import GRASP_TYPE_NAMES
from pipeline.objects.classes import CLASSES
from pipeline.sim import candidates as K
from pipeline.sim import hand as H

WAYPOINT_DIM = H.NWAYPOINT  # 27: wrist position 3, wrist quaternion 4, 20 finger/wrist targets (5.3)
NWAYPOINTS = K.NWAYPOINTS  # 10
NTYPES = len(GRASP_TYPE_NAMES)  # 10
GRASP_DIM = NWAYPOINTS * WAYPOINT_DIM + NTYPES  # 280: the grasp vector of 5.3
BALANCE_METHODS = ("weight", "subsample", "none")
#: Why a grasp is left out, in the order a reason is assigned when several hold (every flag is also counted alone).
EXCLUSION_REASONS = ("table_collision", "start_contact", "unstable", "dropped")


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
    patches: np.ndarray | None = None  # uint8 (N, P, P, 3): EM-L's grasp-centred patches (patches.py), if built

    def __len__(self) -> int:
        return len(self.label)

    def __post_init__(self) -> None:
        n, v = len(self.label), len(self.images)
        m = n if self.patches is None else len(self.patches)
        if not (len(self.view_index) == len(self.grasp) == len(self.weight) == len(self.rows) == m == n):
            raise ValueError("GraspData: per-grasp arrays (patches too) and rows differ in length")
        if len(self.view_class) != v:
            raise ValueError("GraspData: view_class and images differ in length")
        if n and (self.view_index.min() < 0 or self.view_index.max() >= v):
            raise ValueError("GraspData: view_index points outside images")
        if self.grasp.ndim != 2 or (n and self.grasp.shape[1] != GRASP_DIM):
            raise ValueError(f"GraspData: grasp vectors must be (N, {GRASP_DIM}), got {self.grasp.shape}")


DATASET_SCHEMA = pa.schema(
    [
        ("scene_id", pa.string()),
        ("candidate_id", pa.int32()),
        ("part", pa.string()),  # train | val (training scenes) | test
        ("view", pa.int32()),  # the associated view (5.3.3 step 4): the frame of `grasp`, the image it is seen in
        ("object_id", pa.string()),
        ("class_name", pa.string()),
        ("class_index", pa.int32()),  # pipeline.objects.classes.CLASSES
        ("source", pa.string()),
        ("grasp_type", pa.string()),
        ("grasp_type_index", pa.int32()),  # 0-9; -1: a type outside the ten (one-hot all zero)
        ("rank", pa.int32()),  # GM's likelihood rank in its scene; -1 where the source has none
        ("log_likelihood", pa.float64()),
        ("outcome", pa.string()),
        ("label", pa.int8()),  # 1 success, 0 failure
        ("weight", pa.float32()),  # loss weight (class balancing, `balance`)
        ("grasp", pa.list_(pa.float32(), GRASP_DIM)),
        ("patch", pa.binary()),  # uint8 (P, P, 3): EM-L's patch in the grasp's view (null without evaluative.patch)
    ]
)

DATASET_VIEW_SCHEMA = pa.schema(
    [
        ("scene_id", pa.string()),
        ("view", pa.int32()),
        ("object_id", pa.string()),
        ("class_name", pa.string()),
        ("class_index", pa.int32()),
        ("image_size", pa.int32()),
        ("image", pa.binary()),  # uint8 (S, S, 3)
    ]
)

SUMMARY_SCHEMA = pa.schema(
    [
        ("part", pa.string()),
        ("scenes", pa.int64()),
        ("grasps", pa.int64()),
        ("successes", pa.int64()),
        ("failures", pa.int64()),
        ("success_rate", pa.float64()),
        ("weight_success", pa.float64()),  # total loss weight of the successes (balanced: = weight_failure)
        ("weight_failure", pa.float64()),
    ]
)


# ----------------------------------------------------------------------------------------------
# The grasp vector (5.3)
# ----------------------------------------------------------------------------------------------
def to_camera_frame(waypoints: np.ndarray, eye: np.ndarray, cam_quat: np.ndarray) -> np.ndarray:
    """Waypoints (..., 27) in the thesis's order (pos 3, quat 4 wxyz, 20 targets), world frame, to the frame of a
    camera at `eye` (..., 3) with camera-to-world rotation `cam_quat` (..., 4); broadcasts over leading axes."""
    w = np.asarray(waypoints, float)
    eye, cam_quat = np.asarray(eye, float), T.normalise(np.asarray(cam_quat, float))
    inv = T.quat_conj(cam_quat)
    pos = T.quat_rotate(inv, w[..., 0:3] - eye)
    quat = T.normalise(T.quat_mul(np.broadcast_to(inv, w[..., 3:7].shape), w[..., 3:7]))
    quat = np.where(quat[..., :1] < 0, -quat, quat)
    return np.concatenate([pos, quat, w[..., 7:]], axis=-1)


def to_world_frame(waypoints: np.ndarray, eye: np.ndarray, cam_quat: np.ndarray) -> np.ndarray:
    """Inverse of `to_camera_frame` (quaternion sign: w >= 0)."""
    w = np.asarray(waypoints, float)
    eye, cam_quat = np.asarray(eye, float), T.normalise(np.asarray(cam_quat, float))
    pos = T.quat_rotate(cam_quat, w[..., 0:3]) + eye
    quat = T.normalise(T.quat_mul(np.broadcast_to(cam_quat, w[..., 3:7].shape), w[..., 3:7]))
    quat = np.where(quat[..., :1] < 0, -quat, quat)
    return np.concatenate([pos, quat, w[..., 7:]], axis=-1)


def grasp_type_indices(candidates: pd.DataFrame) -> np.ndarray:
    """int (N,) grasp type 0-9: GM's `grasp_type_index`; otherwise the `grasp_type` name looked up in
    grasp_types.GRASP_TYPE_NAMES; -1 where neither gives one (the random source's `power` is none of the ten)."""
    if "grasp_type_index" in candidates:
        idx = candidates["grasp_type_index"].to_numpy()
        return np.where(pd.isna(idx), -1, idx).astype(np.int64)
    lookup = {name: i for i, name in enumerate(GRASP_TYPE_NAMES)}
    return candidates["grasp_type"].map(lambda t: lookup.get(str(t), -1)).to_numpy(np.int64)


def one_hot(index: np.ndarray, n: int = NTYPES) -> np.ndarray:
    """float32 (N, n) 1-of-n rows (5.3); an index outside 0..n-1 gives an all-zero row."""
    index = np.asarray(index, np.int64)
    out = np.zeros((len(index), n), np.float32)
    ok = (index >= 0) & (index < n)
    out[np.flatnonzero(ok), index[ok]] = 1.0
    return out


def grasp_vectors(waypoints: np.ndarray, eye: np.ndarray, cam_quat: np.ndarray, type_index: np.ndarray) -> np.ndarray:
    """float32 (N, 280): waypoints (N, 270) in MuJoCo control order (candidates.CANDIDATE_SCHEMA) reordered to the
    thesis's, moved to each grasp's camera frame (eye, cam_quat (N, 3/4)), flattened, then the one-hot type."""
    w = H.to_thesis_order(np.asarray(waypoints, float).reshape(-1, NWAYPOINTS, WAYPOINT_DIM))
    cam = to_camera_frame(w, np.asarray(eye, float)[:, None], np.asarray(cam_quat, float)[:, None])
    return np.concatenate([cam.reshape(len(w), NWAYPOINTS * WAYPOINT_DIM), one_hot(type_index)], axis=1).astype(
        np.float32
    )


def network_inputs(images, cams, waypoints, eye, quat, type_index, view_index, size: int, crop, patch=None):
    """The networks' inputs, one function for the dataset and the trial: uint8 (V, size, size, 3) views cropped by
    `crop` (pipeline.grasping.evaluative.inputs; `cams`: the views' camera columns), the (N, 280) `grasp_vectors`
    of grasp i seen in view `view_index[i]` (pose eye[i], quat[i]), positions about the crop's camera-frame point,
    and EM-L's (N, P, P, 3) patches of the uncropped views (pipeline.grasping.evaluative.patches; None: no patch)."""
    top, left, side, origin = INP.crop_boxes(images, cams, crop)
    vec = grasp_vectors(waypoints, eye, quat, type_index)
    patches = None if patch is None else PT.vector_patches(images, cams, view_index, vec, patch)  # camera frame
    if len(vec):
        cols = (np.arange(NWAYPOINTS)[:, None] * WAYPOINT_DIM + np.arange(3)).ravel()  # every waypoint's position
        vec[:, cols] -= np.tile(origin[np.asarray(view_index, np.int64)], NWAYPOINTS).astype(np.float32)
    return INP.crop_images(images, top, left, side, int(size)), vec, patches


# ----------------------------------------------------------------------------------------------
# Exclusions, the validation split, balancing (5.5)
# ----------------------------------------------------------------------------------------------
def exclusion_flags(rollouts: pd.DataFrame) -> pd.DataFrame:
    """Boolean columns per EXCLUSION_REASONS and `keep` (counted and not dropped)."""
    r = rollouts
    flags = pd.DataFrame(
        {
            "table_collision": r["table_collision"].astype(bool).to_numpy(),
            "start_contact": r["start_contact"].astype(bool).to_numpy()
            if "start_contact" in r
            else np.zeros(len(r), bool),
            "unstable": (r["outcome"] == "unstable").to_numpy(),
            "dropped": (r["outcome"] == "dropped").to_numpy(),
        },
        index=r.index,
    )
    counted = r["counted"].astype(bool).to_numpy() if "counted" in r else ~flags.iloc[:, :3].any(axis=1).to_numpy()
    flags["keep"] = counted & ~flags["dropped"].to_numpy()
    return flags


def exclusion_counts(flags: pd.DataFrame) -> dict[str, int]:
    """executed, kept, excluded; `excluded_<reason>`: the first reason of EXCLUSION_REASONS that holds (they sum to
    excluded; `not_counted_other` catches a rollout the executor did not count for a reason not flagged here);
    `flag_<reason>`: every grasp with that flag, kept or not."""
    out = {"executed": len(flags), "kept": int(flags["keep"].sum()), "excluded": int((~flags["keep"]).sum())}
    left = ~flags["keep"].to_numpy()
    for reason in EXCLUSION_REASONS:
        hit = left & flags[reason].to_numpy()
        out[f"excluded_{reason}"] = int(hit.sum())
        left &= ~hit
    out["not_counted_other"] = int(left.sum())
    out.update({f"flag_{reason}": int(flags[reason].sum()) for reason in EXCLUSION_REASONS})
    return out


def validation_scenes(scene_ids: Sequence[str], fraction: float, rng: np.random.Generator) -> set[str]:
    """A seeded `fraction` of the distinct scenes (at least one when fraction > 0 and there are two or more), so
    no scene has grasps on both sides of the train / validation split."""
    scenes = np.array(sorted(set(map(str, scene_ids))), dtype=object)
    if fraction <= 0 or len(scenes) < 2:
        return set()
    k = min(len(scenes) - 1, max(1, int(round(fraction * len(scenes)))))
    return set(rng.choice(scenes, size=k, replace=False).tolist())


def balance(label: np.ndarray, method: str, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Class balance of a training split (5.5: "equal numbers of successes and failures").

    Returns (keep mask, weight). `weight`: every grasp kept, weighted so that successes and failures carry equal
    total weight and the mean weight is 1 (w = N / (2 N_c)); with few successes this keeps all the data.
    `subsample`: the thesis's way, a seeded draw of the majority class down to the minority's count, weight 1.
    `none`: as collected. A split with one class only is left as it is (nothing to balance against)."""
    label = np.asarray(label).astype(np.int64)
    n = len(label)
    keep, weight = np.ones(n, bool), np.ones(n, np.float32)
    counts = np.bincount(label, minlength=2)
    if method not in BALANCE_METHODS:
        raise ValueError(f"balance method {method!r}: one of {BALANCE_METHODS}")
    if method == "none" or counts.min() == 0:
        return keep, weight
    if method == "weight":
        weight = (n / (2.0 * counts[label])).astype(np.float32)
        return keep, weight
    major = int(np.argmax(counts))
    drop = rng.choice(np.flatnonzero(label == major), size=int(counts[major] - counts[1 - major]), replace=False)
    keep[drop] = False
    return keep, weight


# ----------------------------------------------------------------------------------------------
# Building a split
# ----------------------------------------------------------------------------------------------
def _class_index(names: pd.Series) -> np.ndarray:
    lookup = {c: i for i, c in enumerate(CLASSES)}
    return names.map(lambda c: lookup.get(str(c), -1)).to_numpy(np.int64)


def build_views(views: pd.DataFrame, scenes: pd.DataFrame) -> tuple[pd.DataFrame, np.ndarray]:
    """DATASET_VIEW_SCHEMA rows but the image: every scene view (view >= 0; the fixed robot camera is not a training
    view) once, with its object's class and camera columns, and their stored images (V, S, S, 3)."""
    v = views[views["view"] >= 0].merge(
        scenes[["scene_id", "object_id", "class_name"]], on="scene_id", how="inner", validate="many_to_one"
    )
    v = v.sort_values(["scene_id", "view"], kind="stable").reset_index(drop=True)
    sizes = v["image_size"].astype(int).unique()
    if len(sizes) > 1:
        raise ValueError(f"views stored at several sizes: {sorted(sizes)}")
    s = int(sizes[0]) if len(sizes) else 0
    stack = np.empty((len(v), s, s, 3), np.uint8)
    for i, b in enumerate(v["image"]):
        stack[i] = np.frombuffer(b, np.uint8).reshape(s, s, 3)
    cams = [c for c in INP.CAMERA_COLUMNS if c in v]  # the object crop needs them; the middle crop does not
    out = v[["scene_id", "view", "object_id", "class_name", *cams]].copy()
    out["class_index"] = _class_index(v["class_name"])
    return out, stack


@dataclass
class BuiltSplit:
    grasps: pd.DataFrame  # DATASET_SCHEMA
    views: pd.DataFrame  # DATASET_VIEW_SCHEMA
    summary: pd.DataFrame  # SUMMARY_SCHEMA: per part
    counts: dict[str, Any]  # exclusions, balancing, the objects check


def reference_views(views: pd.DataFrame, scene_ids: pd.Series) -> np.ndarray:
    """The reference view's index of each scene in `scene_ids`: the view test grasps are scored in (5.6's protocol:
    every candidate of a scene in one view, so that inside a scene only the grasps differ)."""
    ref = views.loc[views["reference"].astype(bool), ["scene_id", "view"]].drop_duplicates("scene_id")
    view = scene_ids.astype(str).map(dict(zip(ref["scene_id"].astype(str), ref["view"].astype(int), strict=True)))
    if view.isna().any():
        raise ValueError(f"{int(view.isna().sum())} test grasps' scenes have no reference view")
    return view.to_numpy(np.int32)


def build_split(
    split: str,
    scenes: pd.DataFrame,
    views: pd.DataFrame,
    candidates: pd.DataFrame,
    rollouts: pd.DataFrame,
    catalog: pd.DataFrame,
    params: Mapping[str, Any],
    rng: np.random.Generator,
) -> BuiltSplit:
    """One split of the dataset (module docstring). `params`: the `evaluative` keys image_size, val_fraction,
    balance, score_view, crop (inputs.crop_params) and patch (patches.patch_params; images, grasp vectors and
    EM-L's patches from `network_inputs`). The training split is divided by scene into train / val, and both parts
    are balanced by `params["balance"]` (val too, so early stopping sees the loss being trained); test is left as collected, each
    grasp in its scene's reference view (`score_view: reference`) or in the view it was assigned (`assigned`).
    Training grasps keep their assigned views: one grasp seen from many sides across the set (5.3.3 step 4)."""
    objects_split = dict(zip(catalog["object_id"].astype(str), catalog["split"].astype(str), strict=False))
    wrong = sorted({o for o in scenes["object_id"].astype(str) if objects_split.get(o) != split})
    if wrong:  # 5.4: test scenes use only test objects (and training scenes only training objects)
        raise ValueError(f"{split} scenes use objects outside the {split} objects: {wrong[:5]}")
    cand_cols = [c for c in candidates.columns if c not in ("object_id", "class_name")]
    ex = rollouts[["scene_id", "candidate_id", "outcome", "success", "counted", "table_collision", "start_contact"]]
    ex = ex.merge(candidates[cand_cols], on=["scene_id", "candidate_id"], how="inner", validate="one_to_one")
    ex = ex.merge(scenes[["scene_id", "object_id", "class_name"]], on="scene_id", how="inner", validate="many_to_one")
    flags = exclusion_flags(ex)
    counts: dict[str, Any] = exclusion_counts(flags)
    ex = ex[flags["keep"].to_numpy()].reset_index(drop=True)
    if split == "test" and params["score_view"] == "reference":
        ex["view"] = reference_views(views, ex["scene_id"])
    table, stack = build_views(views, scenes)
    cams = views[["scene_id", "view", "eye", "quat"]]
    ex = ex.merge(cams, on=["scene_id", "view"], how="inner", validate="many_to_one")
    if len(ex) != counts["kept"]:
        raise ValueError(f"{counts['kept'] - len(ex)} kept grasps have no view row")
    ex = ex.sort_values(["scene_id", "candidate_id"], kind="stable").reset_index(drop=True)
    types = grasp_type_indices(ex)
    eye = np.stack(ex["eye"].to_numpy()) if len(ex) else np.zeros((0, 3))
    quat = np.stack(ex["quat"].to_numpy()) if len(ex) else np.zeros((0, 4))
    wps = np.stack(ex["waypoints"].to_numpy()) if len(ex) else np.zeros((0, NWAYPOINTS * WAYPOINT_DIM))
    key = pd.MultiIndex.from_frame(table[["scene_id", "view"]].astype({"view": np.int64}))
    vi = key.get_indexer(pd.MultiIndex.from_frame(ex[["scene_id", "view"]].astype({"view": np.int64})))
    if (vi < 0).any():
        raise ValueError(f"{int((vi < 0).sum())} kept grasps' views are not scene views")
    size = int(params["image_size"])
    crop, patch = INP.crop_params(params.get("crop")), PT.patch_params(params.get("patch"))
    images, vec, patches = network_inputs(
        stack, INP.camera_columns(table), wps, eye, quat, types, vi, size, crop, patch
    )
    label = (ex["outcome"] == "success").to_numpy(np.int8)
    part = np.full(len(ex), "test" if split == "test" else "train", dtype=object)
    weight = np.ones(len(ex), np.float32)
    keep = np.ones(len(ex), bool)
    if split != "test":
        val = validation_scenes(ex["scene_id"], float(params["val_fraction"]), rng)
        part[ex["scene_id"].isin(val).to_numpy()] = "val"
        for p in ("train", "val"):
            sel = np.flatnonzero(part == p)
            k, w = balance(label[sel], str(params["balance"]), rng)
            keep[sel], weight[sel] = k, w
        counts["balance_dropped"] = int((~keep).sum())
    counts["type_unknown"] = int((types < 0).sum())
    grasps = pd.DataFrame(
        {
            "scene_id": ex["scene_id"].astype(str),
            "candidate_id": ex["candidate_id"].astype(np.int32),
            "part": part,
            "view": ex["view"].astype(np.int32),
            "object_id": ex["object_id"].astype(str),
            "class_name": ex["class_name"].astype(str),
            "class_index": _class_index(ex["class_name"]).astype(np.int32),
            "source": ex["source"].astype(str),
            "grasp_type": ex["grasp_type"].astype(str),
            "grasp_type_index": types.astype(np.int32),
            "rank": (ex["rank"].fillna(-1) if "rank" in ex else pd.Series(-1, index=ex.index)).astype(np.int32),
            "log_likelihood": ex["log_likelihood"].astype(float),
            "outcome": ex["outcome"].astype(str),
            "label": label,
            "weight": weight,
            "grasp": list(vec),
            "patch": [None] * len(ex) if patches is None else [x.tobytes() for x in patches],
        }
    )[keep].reset_index(drop=True)
    out_views = table[["scene_id", "view", "object_id", "class_name", "class_index"]].assign(image_size=size)
    out_views["image"] = [np.ascontiguousarray(im).tobytes() for im in images]
    return BuiltSplit(grasps, out_views, summarise(grasps), counts)


def summarise(grasps: pd.DataFrame) -> pd.DataFrame:
    """SUMMARY_SCHEMA: per part and in all, scenes, grasps, successes and each class's total weight."""
    rows = []
    parts = [p for p in ("train", "val", "test") if (grasps["part"] == p).any()]
    for p in [*parts, "all"]:
        g = grasps if p == "all" else grasps[grasps["part"] == p]
        lab = g["label"].to_numpy()
        rows.append(
            {
                "part": p,
                "scenes": int(g["scene_id"].nunique()),
                "grasps": len(g),
                "successes": int(lab.sum()),
                "failures": int((lab == 0).sum()),
                "success_rate": float(lab.mean()) if len(g) else float("nan"),
                "weight_success": float(g["weight"].to_numpy()[lab == 1].sum()),
                "weight_failure": float(g["weight"].to_numpy()[lab == 0].sum()),
            }
        )
    return pd.DataFrame(rows)


# ----------------------------------------------------------------------------------------------
# Loading
# ----------------------------------------------------------------------------------------------
def load_grasp_data(grasps_path: str, views_path: str, part: str | None = None, all_views: bool = False) -> GraspData:
    """The GraspData of a dataset split: grasps (optionally only one `part`: train, val, test) joined with their
    views by (scene_id, view). Only the views the grasps use are loaded unless `all_views` (backbone pretraining
    reads every view of the split's scenes)."""
    g = read_parquet(grasps_path)
    if part is not None:
        g = g[g["part"] == part].reset_index(drop=True)
    v = read_parquet(views_path)
    size = int(v["image_size"].iloc[0]) if len(v) else 0  # kept when no view is selected (an empty part)
    if all_views:
        v = v[v["scene_id"].isin(set(g["scene_id"]))].reset_index(drop=True) if part is not None else v
    else:
        used = pd.MultiIndex.from_frame(g[["scene_id", "view"]])
        v = v[pd.MultiIndex.from_frame(v[["scene_id", "view"]]).isin(used)].reset_index(drop=True)
    return grasp_data(g, v, size)


def grasp_data(grasps: pd.DataFrame, views: pd.DataFrame, image_size: int = 0) -> GraspData:
    """GraspData from DATASET_SCHEMA and DATASET_VIEW_SCHEMA frames (`image_size`: the side of an empty one)."""
    sizes = views["image_size"].astype(int).unique()
    if len(sizes) > 1:
        raise ValueError(f"views of several image sizes: {sorted(sizes)}")
    s = int(sizes[0]) if len(sizes) else int(image_size)
    images = np.empty((len(views), s, s, 3), np.uint8)
    for i, b in enumerate(views["image"]):
        images[i] = np.frombuffer(b, np.uint8).reshape(s, s, 3)
    key = pd.MultiIndex.from_frame(views[["scene_id", "view"]].astype({"view": np.int64}))
    index = key.get_indexer(pd.MultiIndex.from_frame(grasps[["scene_id", "view"]].astype({"view": np.int64})))
    if (index < 0).any():
        raise ValueError(f"{int((index < 0).sum())} grasps have no row in the views table")
    grasp = np.stack(grasps["grasp"].to_numpy()).astype(np.float32) if len(grasps) else np.zeros((0, GRASP_DIM))
    return GraspData(
        images=images,
        view_class=views["class_index"].to_numpy(np.int64),
        view_index=index.astype(np.int64),
        grasp=grasp.astype(np.float32),
        label=np.array(grasps["label"], np.int64),  # copies: arrow-backed arrays are read-only
        weight=np.array(grasps["weight"], np.float32),
        rows=grasps.drop(columns=["grasp", "patch"], errors="ignore").reset_index(drop=True),
        patches=PT.decode_patches(grasps["patch"]) if "patch" in grasps else None,
    )


def storage_per_grasp(grasps: int, views: int, image_size: int = 224) -> dict[str, float]:
    """Bytes per grasp, uncompressed: the grasp vector (float32) and, for the images, once per view against once
    per grasp (the thesis's scale: 1,081,332 grasps, 20,025 scenes x 20 views)."""
    image = image_size * image_size * 3
    vector = GRASP_DIM * 4
    return {
        "vector_bytes": float(vector),
        "image_bytes": float(image),
        "per_grasp_views_once": vector + image * views / grasps,
        "per_grasp_image_each": float(vector + image),
        "total_views_once_gb": (vector * grasps + image * views) / 1e9,
        "total_image_each_gb": (vector + image) * grasps / 1e9,
    }


def views_only(data: GraspData, max_views: int = 0, rng: np.random.Generator | None = None) -> GraspData:
    """The views of `data` without its grasps (backbone pretraining reads images and classes only); a seeded draw
    of at most `max_views` of them when max_views > 0."""
    idx = np.arange(len(data.images))
    if 0 < max_views < len(idx):
        idx = np.sort((rng or np.random.default_rng(0)).choice(idx, size=max_views, replace=False))
    return GraspData(
        images=data.images[idx],
        view_class=data.view_class[idx],
        view_index=np.zeros(0, np.int64),
        grasp=np.zeros((0, GRASP_DIM), np.float32),
        label=np.zeros(0, np.int64),
        weight=np.zeros(0, np.float32),
        rows=pd.DataFrame(),
    )
