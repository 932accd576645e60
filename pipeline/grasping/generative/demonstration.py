"""The scripted demonstrator: ten named grasp types, each found in simulation, recorded as a human demonstration.

Thesis Section 5.2.1: "during the demonstration of a grasp, the final hand pose, along with the object's model, is
recorded"; Section 5.2.2: "the configurations of the hand ... [are] saved at a number of points along the
trajectory"; Section 5.2.5: GM "was trained with ten example grasps, as shown in Figure 5.3. For each grasp, seven
views of the considered object were acquired", 70 (grasp, view) models in all.  The thesis's ten grasps were
demonstrated by a person on a real hand; here (docs/architecture.md sections 2.2 item 3 and 6.6) a scripted
demonstrator finds them in the simulator the rest of Part II uses:

1. `pipeline.grasping.generative.grasp_types.GRASP_TYPES` is THE list of grasp types of the pipeline (index 0-9), each a
   parameterised strategy; `pipeline.grasping.generative.grasp_strategy` turns a type's parameters into waypoints on the
   settled object.
2. `search` samples those parameters in batches on training objects of suitable classes (`choose_objects`, in
   demonstration scenes: `demo_scene_row`), executes them with the existing open-loop executor
   (`pipeline.sim.rollout`), and keeps the successful grasp that is most stable: the smallest object motion while
   the hand closes (`push`) and in the hand from the grip to the end of the hold (`slip`), with no table contact, no
   hand-object contact at the first waypoint and the type's contacts at the grip.  Budgeted (`DemoConfig.max_tries`
   executed grasps per type); a type without a qualifying grasp is recorded as such (`found = False`), never faked.
   Deterministic for a seed.
3. `demonstrate` records each found grasp "as a human demonstration would be" (`DEMO_SCHEMA`;
   `pipeline.grasping.generative.demo_recording`): the scene (a full `scenes.SCENE_SCHEMA` row, so the scene can be rebuilt:
   `scene_of`, `replay`), the object's settled pose (before the grasp) and its pose at the grip, the 10 commanded
   waypoints + closing targets, the hand as the simulator actually had it -- wrist pose and the 24 joint angles at
   each waypoint of the approach and at the grip after closing -- and the hand-object contacts at the grip.
4. `pipeline.grasping.generative.demo_views` renders the 7 views of each demonstrated scene (5.2.5), draws Figure 5.3 and
   writes the MCAP log.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa

from pipeline.core import transforms as T
from pipeline.core.seeds import rng_for
from pipeline.grasping.generative import demo_robustness as RP
from pipeline.grasping.generative.demo_recording import (
    record,
    score_attempts,
    settled_grip,
)
from pipeline.grasping.generative.grasp_strategy import object_geometry, propose, sample_params
from pipeline.grasping.generative.grasp_types import GRASP_TYPE_NAMES, PARAMS, GraspType, grasp_type
from pipeline.sim import hand as H
from pipeline.sim import rollout as R
from pipeline.sim import scenes as S

NWAYPOINTS = R.NWAYPOINTS
NJOINTS = len(H.JOINTS)


# ----------------------------------------------------------------------------------------------
# Demonstration scenes
# ----------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class DemoConfig:
    """Settings of the demonstrator (a `grasping.demonstrate` config mapping; every key optional)."""

    max_tries: int = 96  # executed grasps per type, over all its objects
    batch: int = 16  # grasps sampled and executed together (one `mujoco.rollout` call)
    # objects of suitable classes tried in turn (each gets max_tries / objects_per_type = 32): a third one for the
    # types that find no robust grasp on the first two (handle_hook: mug, jug, then a teacup)
    objects_per_type: int = 3
    max_draws: int = 8  # batches of draws per executed batch before giving up on an object (invalid proposals)
    # a demonstration: success (5.3.3) without table contact, no contact at waypoint 0, in hand at the end, and
    # in-hand motion from the grip to the end of the hold within these limits
    max_slip_m: float = 0.04
    max_slip_rad: float = 0.8
    # a batch whose best demonstration is at least this stable ends the search early (score below)
    good_score: float = 4.0
    slip_scale_m: float = 0.01  # stability score = slip / slip_scale_m + rotation / slip_scale_rad
    slip_scale_rad: float = 0.1
    back: float = 0.12  # approach length, m
    settle_s: float = 1.5  # utensils leaning in their cup and balls take about 1 s to come to rest
    friction: float = 0.75  # the middle of Section 5.4's [0.5, 1]
    views: int = 7  # Section 5.2.5
    view_distance: float = 0.6  # m from the table centre (Section 5.3.3's camera distances are 0.45-0.75 m)
    view_elevations_deg: tuple[float, ...] = (30.0, 43.5, 57.0)  # cycled over the views (5.3.3: 30-57 deg)
    # a demonstration a user can repeat (5.2.5; `demo_robustness`): the `robust_candidates` most stable qualifying
    # grasps of a batch re-run `robust_trials` times with the object re-placed by U(+-pos) per table axis and
    # U(+-yaw) about the vertical; one succeeding in at least `robust_need` of them is preferred, and the search
    # goes on (next batch, next object) until one is found or the budget is spent (0 trials: score only)
    robust_trials: int = 24
    robust_need: float = 1.0
    robust_candidates: int = 4
    robust_pos_noise_m: float = 0.005
    robust_yaw_noise_deg: float = 5.0
    threads: int = 2

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any] | None) -> DemoConfig:
        cfg = dict(cfg or {})
        kw = {}
        for k, f in cls.__dataclass_fields__.items():
            if k in cfg:
                kw[k] = tuple(cfg[k]) if isinstance(cfg[k], list) else type(f.default)(cfg[k])
        return cls(**kw)


def choose_objects(catalog: pd.DataFrame, gt: GraspType, rng: np.random.Generator, split: str = "train") -> list:
    """Training objects of the type's suitable classes whose size suits the strategy (`GraspType.fits`, when the
    catalogue has dims), in the order the demonstrator tries them: round robin over the classes in the type's
    order (so a second try goes to another class), objects of one class in a seeded random order.  Dict rows."""
    objs = catalog[catalog["split"] == split] if "split" in catalog else catalog
    if {"dim_x", "dim_y", "dim_z"} <= set(objs.columns):
        objs = objs[[gt.suits(d) for d in objs[["dim_x", "dim_y", "dim_z"]].to_numpy()]]
    queues = []
    for cls in gt.classes:
        rows = objs[objs["class_name"] == cls].sort_values("object_id")
        queues.append([rows.iloc[int(i)].to_dict() for i in rng.permutation(len(rows))])
    out = []
    for r in range(max((len(q) for q in queues), default=0)):
        out += [q[r] for q in queues if r < len(q)]
    return out


def view_cameras(cfg: DemoConfig, target_xy: Sequence[float] = (0.0, 0.0), target_z: float = 0.0) -> dict:
    """The fixed spread of `cfg.views` demonstration views (5.2.5): azimuths evenly round the object
    (2 pi k / V), elevations cycling through `cfg.view_elevations_deg`, all at `cfg.view_distance` from the
    table's centre (the scenes' convention, 5.3.3 step 2), looking at the object's settled centre
    (`target_xy`, `target_z`; the demonstration object stands at the table's centre)."""
    v = int(cfg.views)
    az = 2 * math.pi * np.arange(v) / v
    el = np.deg2rad(np.resize(np.asarray(cfg.view_elevations_deg, float), v))
    target = np.tile([float(target_xy[0]), float(target_xy[1]), float(target_z)], (v, 1))
    return {"azimuth": az, "elevation": el, "distance": np.full(v, cfg.view_distance), "target": target}


def demo_scene_row(obj: Mapping[str, Any], gt: GraspType, rng: np.random.Generator, seed: int, cfg: DemoConfig):
    """A `scenes.SCENE_SCHEMA` row for demonstrating `gt` on `obj`, as a person would set it up: the object at the
    table's centre, upright (mugs and cups too), turned by a seeded yaw; utensils in their cup of water; scale 1,
    the middle of its class's weight range, friction `cfg.friction`.  Its cameras are the demonstration views
    (`view_cameras`, looking at the table centre until the settled pose is known)."""
    placement = "in_water_cup" if str(obj.get("placement")) == "in_water_cup" else "upright_turn"
    lo, hi = S.weight_range_g(obj)
    cams = view_cameras(cfg)
    return {
        "scene_id": f"demo-{gt.index:02d}-{obj['object_id']}",
        "split": "train",
        "shard": 0,
        "index": gt.index,
        "object_id": str(obj["object_id"]),
        "class_name": str(obj["class_name"]),
        "model_path": str(obj.get("model_path", "")),
        "placement": placement,
        "scale": 1.0,
        "mass_kg": (lo + hi) / 2000.0,
        "friction": float(cfg.friction),
        "pos_x": 0.0,
        "pos_y": 0.0,
        "quat": T.yaw_quat(rng.uniform(0, 2 * math.pi)).tolist(),
        "cam_azimuth": cams["azimuth"].tolist(),
        "cam_elevation": cams["elevation"].tolist(),
        "cam_distance": cams["distance"].tolist(),
        "cam_target": cams["target"].tolist(),
        "reference_view": 0,
        "seed": int(seed),
    }


# ----------------------------------------------------------------------------------------------
# Search
# ----------------------------------------------------------------------------------------------
@dataclass
class Trial:
    """The executed grasps of one search and the best demonstration among them (None if none qualified)."""

    attempts: pd.DataFrame  # one row per executed grasp: object, params, outcome, stability
    best: dict | None  # the recorded demonstration (see `record`)
    tries: int
    successes: int
    objects: list[str]
    wall_s: float


def search(
    gt: GraspType,
    objects: Sequence[Mapping[str, Any]],
    rng: np.random.Generator,
    cfg: DemoConfig = DemoConfig(),
    *,
    executor: R.Executor | None = None,
    timing: R.Timing | None = None,
    root: str | Path = ".",
    physics: Mapping[str, Any] | None = None,
    hand_settings: H.HandSettings | None = None,
    seed: int = 0,
) -> Trial:
    """Find the most stable successful grasp of type `gt` on the first of `objects` that yields one.

    Per object (at most `cfg.objects_per_type` on which grasps could be placed, each with an equal share of
    `cfg.max_tries`; an object the strategy cannot be placed on is skipped after `cfg.max_draws`): build the scene
    (`demo_scene_row`), settle it once, then repeatedly draw `cfg.batch` parameter rows, drop the invalid proposals
    (`propose`), execute the rest in one `Executor.run`, and score them.  A grasp qualifies when it succeeds
    (5.3.3), touches the table at no time before the lift, does not touch the object at the first waypoint, still
    touches it at the end, and the object moves less than `cfg.max_slip_m` / `cfg.max_slip_rad` in the hand from
    the grip (after closing) to the end of the hold.  The `cfg.robust_candidates` most stable qualifying grasps of
    a batch are re-run under re-placement noise (`cfg.robust_trials`, one draw from (seed, type name) for the whole
    search, so the shares are paired); the best is robust enough (share >= `cfg.robust_need`; else the largest
    share), then the most stable (smallest slip / slip_scale_m + turn / slip_scale_rad).  The search ends when a
    robust enough best has a score <= `cfg.good_score`, moves to the next object while none is robust enough, and
    otherwise ends when the budget is spent.
    """
    from pipeline.sim.candidates import Clearance
    from pipeline.sim.catalog import object_source

    t0 = time.perf_counter()
    timing = timing or R.Timing()
    own = executor is None
    ex = executor or R.Executor(cfg.threads)
    clearance = Clearance()
    rows, best, tries, successes, tried = [], None, 0, 0, []
    noise = RP.draw_noise(rng_for(seed, "demonstrate_noise", gt.name), cfg.robust_trials, cfg.robust_pos_noise_m,
                          cfg.robust_yaw_noise_deg)  # fmt: skip
    per_object = max(1, int(cfg.max_tries) // max(1, int(cfg.objects_per_type)))
    try:
        searched = 0  # objects on which grasps were executed; one the strategy cannot be placed on does not count
        for obj in list(objects)[: 3 * max(1, int(cfg.objects_per_type))]:
            if robust_enough(best, cfg) or tries >= cfg.max_tries or searched >= max(1, int(cfg.objects_per_type)):
                break
            row = demo_scene_row(obj, gt, rng, seed, cfg)
            scene = S.build_scene(row, object_source(row, root), physics=physics, hand_settings=hand_settings)
            base = S.initial_state(scene, settle_s=cfg.settle_s)
            geo = object_geometry(scene, base)
            tried.append(str(obj["object_id"]))
            used = 0
            while used < per_object and tries < cfg.max_tries:
                n = min(cfg.batch, per_object - used, cfg.max_tries - tries)
                params, wps, close = _draw_valid(gt, geo, rng, n, cfg, clearance)
                if len(params) == 0:
                    break  # the strategy cannot be placed on this object: try the next one
                if used == 0:
                    searched += 1
                res = ex.run(scene, wps, close, timing, keep=len(wps), base_state=base)
                stats = score_attempts(gt, scene, res, timing, cfg, base)
                att = pd.concat([res.outcomes.drop(columns=["candidate_id"]), stats], axis=1)
                att.insert(0, "try", np.arange(tries, tries + len(wps), dtype=np.int32))
                att.insert(0, "object_id", str(obj["object_id"]))
                att.insert(0, "grasp_type", gt.name)
                att.insert(0, "grasp_type_index", np.int32(gt.index))
                for j, name in enumerate(PARAMS):
                    att[name] = params[:, j]
                rows.append(att)
                tries += len(wps)
                used += len(wps)
                successes += int(att["qualified"].sum())
                ok = np.flatnonzero(att["qualified"].to_numpy())
                att["robust_success"] = np.nan
                # the most stable qualifying grasps, tested under re-placement noise (`demo_robustness`)
                test = ok[np.argsort(att["score"].to_numpy()[ok], kind="stable")]
                if robust_enough(best, cfg):  # only a more stable grasp can beat a robust one: test no other
                    test = test[att["score"].to_numpy()[test] < best["score"]]
                test = test[: max(1, cfg.robust_candidates)]
                if len(test):
                    share = RP.noise_success(ex, scene, base, geo.pos, wps[test], close[test], timing, *noise)
                    att.loc[test, "robust_success"] = share
                    keys = [preference(s, att["score"].iloc[i], cfg) for s, i in zip(share, test)]
                    i = int(test[max(range(len(keys)), key=keys.__getitem__)])
                    if best is None or max(keys) > preference(best["robust_success"], best["score"], cfg):
                        best = record(gt, row, scene, geo, base, wps[i], close[i], params[i], res, i, timing)
                        best.update({k: float(att[k].iloc[i]) for k in STABILITY})
                    if robust_enough(best, cfg) and best["score"] <= cfg.good_score:
                        break
    finally:
        if own:
            ex.close()
    attempts = pd.concat(rows, ignore_index=True) if rows else pd.DataFrame()
    return Trial(attempts, best, tries, successes, tried, time.perf_counter() - t0)


STABILITY = ("score", "push_m", "push_rad", "slip_m", "slip_rad", "robust_success")


def preference(share: float, score: float, cfg: DemoConfig) -> tuple[float, float]:
    """Which demonstration is better: robust enough (any share >= `robust_need` ties), else the larger share; then
    the more stable (lower score). Without noise trials every share is 1 and only the score counts."""
    return (min(float(share), cfg.robust_need), -float(score))


def robust_enough(best: dict | None, cfg: DemoConfig) -> bool:
    return best is not None and best["robust_success"] >= cfg.robust_need


def _draw_valid(gt, geo, rng, n, cfg, clearance):
    """Up to n valid proposals, drawing batches of n until enough are valid or `cfg.max_draws` batches are spent."""
    ps, ws, cs = [], [], []
    got = 0
    for _ in range(int(cfg.max_draws)):
        p = sample_params(gt, rng, n)
        w, c, ok = propose(gt, geo, p, back=cfg.back, clearance=clearance)
        ps.append(p[ok])
        ws.append(w[ok])
        cs.append(c[ok])
        got += int(ok.sum())
        if got >= n:
            break
    return np.concatenate(ps)[:n], np.concatenate(ws)[:n], np.concatenate(cs)[:n]


# ----------------------------------------------------------------------------------------------
# All ten demonstrations
# ----------------------------------------------------------------------------------------------
def _f64(n: int) -> pa.DataType:
    return pa.list_(pa.float64(), n)


DEMO_SCHEMA = pa.schema(
    [
        ("grasp_type_index", pa.int32()),
        ("grasp_type", pa.string()),
        ("found", pa.bool_()),  # False: no grasp of this type qualified within the budget (the rest is null)
        *[f for f in S.SCENE_SCHEMA],  # the demonstration scene (object at the table centre, its 7 cameras)
        ("settle_s", pa.float64()),  # settling before the grasp; replays need the same
        ("object_pos", _f64(3)),  # settled object pose (world; before the grasp; what the views show)
        ("object_quat", _f64(4)),
        ("object_lo", _f64(3)),  # bounding box in the object frame, m
        ("object_hi", _f64(3)),
        ("params", _f64(len(PARAMS))),  # the strategy's parameters, in `PARAMS` order
        ("waypoints", _f64(NWAYPOINTS * H.NWAYPOINT)),  # 10 x 27 commanded, MuJoCo control order (hand.py)
        ("close_ctrl", _f64(H.NCTRL)),
        ("approach_wrist_pos", _f64(NWAYPOINTS * 3)),  # actual wrist pose at each waypoint's time (5.2.2)
        ("approach_wrist_quat", _f64(NWAYPOINTS * 4)),
        ("approach_joints", _f64(NWAYPOINTS * NJOINTS)),  # actual 24 joint angles (hand.JOINTS order)
        ("grip_wrist_pos", _f64(3)),  # actual, after closing (5.2.1 "the final hand pose")
        ("grip_wrist_quat", _f64(4)),
        ("grip_joints", _f64(NJOINTS)),
        ("grip_wrist_pos_settled", _f64(3)),  # the grip relative to the object, on its settled pose
        ("grip_wrist_quat_settled", _f64(4)),
        ("object_grip_pos", _f64(3)),  # object pose at the grip
        ("object_grip_quat", _f64(4)),
        ("contact_links", pa.list_(pa.string())),  # hand-object contacts at the grip: link of each
        ("contact_pos", pa.list_(pa.float64())),  # ... and its world position (flattened n x 3)
        ("lift_gain_m", pa.float64()),
        ("hold_trans_m", pa.float64()),
        ("hold_rot_rad", pa.float64()),
        ("contacts_end", pa.int32()),
        ("push_m", pa.float64()),  # object motion from its settled pose to the grip
        ("push_rad", pa.float64()),
        ("slip_m", pa.float64()),  # object motion in the hand (palm frame) from the grip to the end of the hold
        ("slip_rad", pa.float64()),
        ("score", pa.float64()),  # stability score (lower = more stable)
        ("robust_success", pa.float64()),  # share of the search's re-placement trials it succeeded in (1: none run)
        ("tries", pa.int32()),  # executed grasps of the search
        ("qualified", pa.int32()),  # ... that qualified as demonstrations
        ("successes", pa.int32()),  # ... that lifted the object (5.3.3)
        ("objects_tried", pa.list_(pa.string())),
        ("search_s", pa.float64()),  # wall time of the search
    ]
)

ATTEMPT_COLUMNS = (
    "grasp_type_index grasp_type object_id try outcome success table_collision lift_gain_m hold_trans_m "
    "hold_rot_rad contacts_end first_contact grip_links intended push_m push_rad slip_m slip_rad qualified score "
    "robust_success"
).split() + list(PARAMS)


@dataclass
class Demonstrations:
    """What `demonstrate` returns: the table (DEMO_SCHEMA, one row per type), every executed attempt, and the
    kept trajectories of the demonstrations (for MCAP; not stored in the table)."""

    demos: pd.DataFrame
    attempts: pd.DataFrame
    trajectories: dict[int, dict]  # grasp_type_index -> executed trajectory (`record`'s "trajectory")


def _row(gt: GraspType, trial: Trial, cfg: DemoConfig) -> dict:
    row: dict[str, Any] = {f.name: None for f in DEMO_SCHEMA}
    row.update(grasp_type_index=gt.index, grasp_type=gt.name, found=trial.best is not None)
    row.update(
        tries=trial.tries,
        qualified=trial.successes,
        successes=int(trial.attempts["success"].sum()) if len(trial.attempts) else 0,
        objects_tried=list(trial.objects),
        search_s=trial.wall_s,
        settle_s=cfg.settle_s,
    )
    b = trial.best
    if b is None:
        return row
    row.update(b["row"])
    for key in ("object_pos", "object_quat", "object_lo", "object_hi", "params", "close_ctrl", "grip_wrist_pos",
                "grip_wrist_quat", "grip_joints", "object_grip_pos", "object_grip_quat"):  # fmt: skip
        row[key] = np.asarray(b[key], float).tolist()
    for key in ("waypoints", "approach_wrist_pos", "approach_wrist_quat", "approach_joints", "contact_pos"):
        row[key] = np.asarray(b[key], float).reshape(-1).tolist()  # flattened (DEMO_SCHEMA's fixed-size lists)
    row["contact_links"] = list(b["contact_links"])
    for key in ("lift_gain_m", "hold_trans_m", "hold_rot_rad", *STABILITY):
        row[key] = float(b[key])
    row["contacts_end"] = int(b["contacts_end"])
    pos, quat = settled_grip(b)
    row["grip_wrist_pos_settled"], row["grip_wrist_quat_settled"] = pos.tolist(), quat.tolist()
    return row


def demonstrate(
    catalog: pd.DataFrame,
    seed: int,
    cfg: DemoConfig = DemoConfig(),
    *,
    types: Sequence[int | str] | None = None,
    root: str | Path = ".",
    physics: Mapping[str, Any] | None = None,
    hand_settings: H.HandSettings | None = None,
    timing: R.Timing | None = None,
    log=None,
) -> Demonstrations:
    """The ten demonstrations (Section 5.2.5): for each grasp type, choose training objects
    (`choose_objects`) and `search` them, with a generator derived from (seed, type name) so each type's result
    depends on nothing else.  The demonstration scenes' cameras look at the settled object (`view_cameras`)."""
    timing = timing or R.Timing()
    rows, attempts, traj = [], [], {}
    with R.Executor(cfg.threads) as ex:
        for key in GRASP_TYPE_NAMES if types is None else types:
            gt = grasp_type(key)
            rng = rng_for(seed, "demonstrate", gt.name)
            objects = choose_objects(catalog, gt, rng)
            trial = search(gt, objects, rng, cfg, executor=ex, timing=timing, root=root, physics=physics,
                           hand_settings=hand_settings, seed=seed)  # fmt: skip
            if trial.best is not None:
                b = trial.best
                centre = np.asarray(b["object_pos"]) + T.quat_to_mat(b["object_quat"]) @ (
                    (np.asarray(b["object_lo"]) + np.asarray(b["object_hi"])) / 2
                )
                b["row"]["cam_target"] = view_cameras(cfg, centre[:2], centre[2])["target"].tolist()
                traj[gt.index] = b["trajectory"]
            rows.append(_row(gt, trial, cfg))
            if len(trial.attempts):
                attempts.append(trial.attempts[ATTEMPT_COLUMNS])
            if log is not None:
                b = trial.best
                log.info(
                    "%d %s on %s: %s after %d tries (%d qualified, %.1f s)",
                    gt.index,
                    gt.name,
                    ",".join(trial.objects) or "-",
                    f"score {b['score']:.2f}" if b else "NOT FOUND",
                    trial.tries,
                    trial.successes,
                    trial.wall_s,
                )
    demos = pd.DataFrame(rows, columns=DEMO_SCHEMA.names)
    att = pd.concat(attempts, ignore_index=True) if attempts else pd.DataFrame(columns=ATTEMPT_COLUMNS)
    return Demonstrations(demos, att, traj)


def scene_of(demo: Mapping[str, Any]) -> dict:
    """The `scenes.SCENE_SCHEMA` row of a demonstration (rebuild it with `scenes.build_scene`)."""
    return {f.name: demo[f.name] for f in S.SCENE_SCHEMA}


def replay(
    demo: Mapping[str, Any],
    *,
    executor: R.Executor | None = None,
    root: str | Path = ".",
    physics: Mapping[str, Any] | None = None,
    hand_settings: H.HandSettings | None = None,
    timing: R.Timing | None = None,
    keep: bool = False,
) -> R.RolloutResult:
    """Run a recorded demonstration again in its rebuilt, re-settled scene (same waypoints and closing targets)."""
    from pipeline.sim.catalog import object_source

    row = scene_of(demo)
    scene = S.build_scene(row, object_source(row, root), physics=physics, hand_settings=hand_settings)
    base = S.initial_state(scene, settle_s=float(demo["settle_s"]))
    w = np.asarray(demo["waypoints"], float).reshape(1, NWAYPOINTS, H.NWAYPOINT)
    c = np.asarray(demo["close_ctrl"], float).reshape(1, H.NCTRL)
    own = executor is None
    ex = executor or R.Executor(1)
    try:
        return ex.run(scene, w, c, timing or R.Timing(), keep=int(keep), base_state=base)
    finally:
        if own:
            ex.close()
