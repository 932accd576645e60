"""The paired trial of thesis Section 5.6 (Table 5.5, Figure 5.14), in simulation, on held-out objects.

Per scene (a seed stream of its own: stage `paired_trial`, never a training or evaluation scene):

1. the object (config `trial.objects`: the test split, or a list of object ids) is placed as in 5.3.3 / 5.4 and
   settled (`sample_trial_scenes`); one view is rendered from the fixed robot camera (`sim.robot_camera`, view -1:
   the reference view, as on the real robot), its cloud, colourised image and depth kept (`render_reference`);
2. the generative model proposes candidates once (5.3.3 step 3 "top 100 of each type" for the robot: the two-stage
   selection of 5.2.5 with `trial.candidates_per_scene`, scaled by profile);
3. every method ranks the same candidates (`pipeline.grasping.evaluation.trial_methods`: `gm` by GM's likelihood
   rank, `random` by a seeded shuffle, and any evaluative network (`gea1` = EM1, `gea2` = EM2) by predicted
   success): a method is a function (candidates of one scene, its reference view row, rng) -> scores, higher is
   better;
4. each method's top-ranked candidate that passes the feasibility filter (`feasibility.feasible`: the robot's
   "kinematically possible ... safe" filter of 5.6) is executed in the identical scene; a candidate picked by
   several methods runs once and each gets its outcome (`pick` then `execute`);
5. success is the robot's criterion of 5.6: lifted for 5 s and held for a further 5 s (`trial.executor` overrides
   `sim.executor`'s lift_s / hold_s / lift_height: parameters of the same executor, pipeline.sim.rollout.Timing).

Feasibility is checked kinematically before execution, never by simulating (`pipeline.grasping.evaluation.feasibility`:
the hand's collision spheres clear of the table along the approach and at closing, the wrist within the arm's
workspace).  A method with no feasible candidate in a scene executes nothing: its outcome there is `none`, a failure
(on the robot it would have had no grasp to perform).

Paired outcome: success = the executed rollout's `success` (pipeline.sim.rollout; a table contact that slipped past
the filter or a start inside the object is a failure, as it would be on the robot); scenes where any executed grasp
was `unstable` (a simulator blow-up, not a grasp outcome) are marked `valid` = False and left out of the McNemar
tables (`pipeline.grasping.evaluation.paired_outcomes`: the paired table, the disagreements, Figure 5.14).
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa

from pipeline.core.mcap import McapLog
from pipeline.grasping.evaluation.feasibility import Feasibility, feasible
from pipeline.grasping.evaluation.trial_methods import RANKERS, Ranker
from pipeline.grasping.generative import stages as gm_stages
from pipeline.sim import camera as C
from pipeline.sim import candidates as K
from pipeline.sim import catalog as CAT
from pipeline.sim import hand as H
from pipeline.sim import rollout as R
from pipeline.sim import rollout_mcap as RM
from pipeline.sim import scene_mcap as SM
from pipeline.sim import scene_sampling as SAMP
from pipeline.sim import scenes as S
from pipeline.sim import stages as SS
from pipeline.sim import views as SV

LOG = logging.getLogger("pipeline.grasping.evaluation.trial")


# ----------------------------------------------------------------------------------------------
# Scenes and the reference view
# ----------------------------------------------------------------------------------------------
def trial_objects(catalog: pd.DataFrame, objects: str | Sequence[str]) -> pd.DataFrame:
    """The catalogue rows the trial samples from: a split's name ("test", "train") or a list of object ids."""
    if isinstance(objects, str):
        sub = catalog[catalog["split"] == objects] if "split" in catalog else catalog
    else:
        missing = sorted(set(objects) - set(catalog["object_id"]))
        if missing:
            raise ValueError(f"trial.objects: {missing} are not in the object catalogue")
        sub = catalog[catalog["object_id"].isin(list(objects))]
    if sub.empty:
        raise ValueError(f"trial.objects {objects!r} selects no object of the catalogue")
    return sub.assign(split="trial")


def sample_trial_scenes(
    catalog: pd.DataFrame,
    objects: str | Sequence[str],
    n: int,
    sim: Mapping[str, Any],
    shard: int,
    rng: np.random.Generator,
    seed: int = 0,
    root: str | Path = ".",
    log: logging.Logger = LOG,
) -> pd.DataFrame:
    """n settled scenes (SCENE_SCHEMA) whose one camera is the fixed robot camera (the reference view)."""
    ranges = SAMP.SceneRanges.from_config({**sim["scenes"], "views": 1})
    scenes = SAMP.sample_scenes(trial_objects(catalog, objects), n, rng, split="trial", shard=shard, ranges=ranges,
                             seed=seed)  # fmt: skip
    rc = sim["robot_camera"]
    scenes["cam_azimuth"] = [[float(rc["azimuth"])]] * len(scenes)
    scenes["cam_elevation"] = [[math.radians(float(rc["elevation_deg"]))]] * len(scenes)
    scenes["cam_distance"] = [[float(rc["distance"])]] * len(scenes)
    scenes["cam_target"] = [[[0.0, 0.0, 0.0]]] * len(scenes)
    scenes["reference_view"] = 0
    return SS.settle_scenes(scenes, sim, root=root, log=log)


def render_reference(
    row: Mapping[str, Any], sim: Mapping[str, Any], rng: np.random.Generator, backend: str = "ray", root: str = "."
) -> tuple[dict[str, Any], np.ndarray]:
    """The robot camera's view of a settled scene: a VIEW_SCHEMA row (view -1, reference) and the noisy depth (m)."""
    scene, intr = SS.camera_scene(row, sim, root)
    eyes, targets = C.view_poses(row)
    with C.DepthCamera(scene, intr, backend) as cam:
        cam.set_state(S.settled_qpos(scene))
        out, view = SS.render_view(cam, sim, rng, row["scene_id"], -1, True, eyes[0], targets[0],
                                   row["cam_azimuth"][0], row["cam_elevation"][0], row["cam_distance"][0])  # fmt: skip
    return out, np.asarray(view.depth, np.float32)


# ----------------------------------------------------------------------------------------------
# Picking and executing
# ----------------------------------------------------------------------------------------------
PICK_SCHEMA = pa.schema(
    [
        ("scene_id", pa.string()),
        ("method", pa.string()),
        ("candidate_id", pa.int32()),  # -1: no feasible candidate
        ("method_rank", pa.int32()),  # the pick's place in the method's ranking: the higher-ranked ones were infeasible
        ("score", pa.float64()),  # the method's score of the pick
        ("gm_rank", pa.int32()),  # the pick's GM likelihood rank
        ("n_candidates", pa.int32()),
        ("n_feasible", pa.int32()),
    ]
)


def pick(
    cands: pd.DataFrame,
    view: Mapping[str, Any],
    ok: np.ndarray,
    methods: Mapping[str, Ranker],
    rngs: Mapping[str, np.random.Generator],
) -> list[dict[str, Any]]:
    """Each method's top-scoring feasible candidate of one scene (ties: the lower candidate id, i.e. GM's order)."""
    rows = []
    ok = np.asarray(ok, bool)
    for name, ranker in methods.items():
        scores = np.asarray(ranker(cands, view, rngs[name]), float) if len(cands) else np.zeros(0)
        order = (
            np.lexsort((cands["candidate_id"].to_numpy(), -np.nan_to_num(scores, nan=-np.inf))) if len(cands) else []
        )
        feas = [i for i in order if ok[i]]
        row = {
            "scene_id": str(view["scene_id"]),
            "method": name,
            "n_candidates": len(cands),
            "n_feasible": int(ok.sum()),
        }
        if feas:
            i = feas[0]
            row |= {
                "candidate_id": int(cands["candidate_id"].iloc[i]),
                "method_rank": int(np.flatnonzero(np.asarray(order) == i)[0]),
                "score": float(scores[i]),
                "gm_rank": int(cands["rank"].iloc[i]) if "rank" in cands else -1,
            }
        else:
            row |= {"candidate_id": -1, "method_rank": -1, "score": math.nan, "gm_rank": -1}
        rows.append(row)
    return rows


def trial_sim(sim: Mapping[str, Any], trial: Mapping[str, Any]) -> dict[str, Any]:
    """`sim` with the trial's executor criterion (5.6: lift 5 s, hold 5 s) and candidate count in place."""
    out = {k: (dict(v) if isinstance(v, Mapping) else v) for k, v in sim.items()}
    out["executor"] = {**sim["executor"], **trial["executor"]}
    out["candidates_per_scene"] = int(trial["candidates_per_scene"])
    out["views_per_scene"] = 1
    return out


OUTCOME_COLUMNS = ("outcome", "success", "counted", "table_collision", "start_contact", "lift_gain_m", "hold_slip_m",
                   "sim_s", "ended")  # fmt: skip


def execute(
    scenes: pd.DataFrame,
    cands: pd.DataFrame,
    picks: pd.DataFrame,
    sim: Mapping[str, Any],
    mcap: McapLog | None = None,
    views: Mapping[str, tuple[Mapping[str, Any], np.ndarray]] | None = None,
    rate_hz: float = 5.0,
    threads: int = 1,
    root: str = ".",
    log: logging.Logger = LOG,
) -> pd.DataFrame:
    """Run every distinct picked candidate once in its scene (`sim` = `trial_sim(...)`) and give each method the
    outcome of its pick; every executed grasp goes to `mcap` with its scene (SceneUpdate), the reference cloud and
    depth image."""
    timing = R.Timing.from_config(sim["executor"])
    chosen = picks[picks["candidate_id"] >= 0][["scene_id", "candidate_id"]].drop_duplicates()
    results, t_ns = [], 0
    with R.Executor(threads, int(sim["executor"]["chunk"])) as ex:
        for _, row in scenes.iterrows():
            sid = str(row["scene_id"])
            ids = chosen.loc[chosen["scene_id"] == sid, "candidate_id"].to_numpy()
            if len(ids) == 0:
                continue
            sub = cands[(cands["scene_id"] == sid) & cands["candidate_id"].isin(ids)].sort_values("candidate_id")
            t0 = time.perf_counter()
            scene = S.build_scene(row.to_dict(), CAT.object_source(row, root), physics=CAT.physics_kwargs(sim),
                                  hand_settings=H.HandSettings.from_config(sim["physics"]))  # fmt: skip
            w, c = K.unpack(sub)
            res = ex.run(scene, w, c, timing, keep=len(sub) if mcap is not None else 0,
                         **R.exit_settings(sim["executor"]))  # fmt: skip
            out = res.outcomes
            out["candidate_id"] = sub["candidate_id"].to_numpy(np.int32)
            res.outcomes = out
            if mcap is not None:
                if views and sid in views:
                    v, depth = views[sid]
                    pts, _ = SV.decode_cloud(v)
                    SM.log_view(mcap, t_ns, points=pts, depth=depth, image=SV.decode_image(v), eye=v["eye"],
                                quat=v["quat"])  # fmt: skip
                t_ns = RM.log_trajectories(mcap, scene, res, t_ns, rate_hz)
            out["wall_s"] = (time.perf_counter() - t0) / len(sub)
            results.append(out)
    executed = pd.concat(results, ignore_index=True) if results else pd.DataFrame(columns=["scene_id", "candidate_id"])
    merged = picks.merge(executed[["scene_id", "candidate_id", *OUTCOME_COLUMNS, "wall_s"]] if len(executed) else
                         executed, on=["scene_id", "candidate_id"], how="left")  # fmt: skip
    none = merged["candidate_id"] < 0
    merged.loc[none, "outcome"] = "none"
    merged["success"] = merged["success"].fillna(False).astype(bool) & ~none
    for col in ("counted", "table_collision", "start_contact"):
        merged[col] = merged[col].fillna(False).astype(bool)
    shared = merged[~none].groupby(["scene_id", "candidate_id"])["method"].transform("count")
    merged["shared"] = False
    merged.loc[~none, "shared"] = shared > 1
    unstable = merged.groupby("scene_id")["outcome"].transform(lambda o: (o == "unstable").any())
    merged["valid"] = ~unstable.astype(bool)
    log.info("executed %d distinct grasps for %d picks over %d scenes", len(executed), int((~none).sum()),
             scenes["scene_id"].nunique())  # fmt: skip
    return merged


TRIAL_OUTCOME_SCHEMA = pa.schema(
    list(PICK_SCHEMA)
    + [
        ("object_id", pa.string()),
        ("class_name", pa.string()),
        ("outcome", pa.string()),  # success, failure, dropped, unstable, none (no feasible candidate)
        ("success", pa.bool_()),
        ("counted", pa.bool_()),
        ("table_collision", pa.bool_()),
        ("start_contact", pa.bool_()),
        ("lift_gain_m", pa.float64()),
        ("hold_slip_m", pa.float64()),
        ("sim_s", pa.float64()),  # simulated time of the grasp (less where it ended early: pipeline.sim.early_exit)
        ("ended", pa.string()),  # why it ended early ("" = ran its full length; null = not executed)
        ("shared", pa.bool_()),  # the same grasp was another method's pick too (executed once)
        ("valid", pa.bool_()),  # no executed grasp of the scene was unstable (enters McNemar)
        ("wall_s", pa.float64()),
    ]
)


def run_shard(
    catalog: pd.DataFrame,
    sim: Mapping[str, Any],
    trial: Mapping[str, Any],
    shard: int,
    rng: Callable[..., np.random.Generator],
    *,
    models: Sequence[Any] = (),
    gm: Mapping[str, Any] | None = None,
    methods: Mapping[str, Ranker] | None = None,
    mcap_path: str | Path | None = None,
    backend: str = "ray",
    threads: int = 1,
    seed: int = 0,
    root: str = ".",
    metadata: Mapping[str, str] | None = None,
    log: logging.Logger = LOG,
) -> dict[str, pd.DataFrame]:
    """One shard of the trial: scenes, reference views, GM candidates, feasibility, picks, execution. `rng(*sub)`
    gives the shard's generators by purpose (scenes, views, gm, and one per method), so adding a method changes no
    other method's draws. `methods` defaults to gm and random; a network method is a `network_ranker`."""
    methods = dict(methods or {m: RANKERS[m] for m in ("gm", "random")})
    tsim = trial_sim(sim, trial)
    scenes = sample_trial_scenes(catalog, trial["objects"], int(trial["scenes_per_shard"]), tsim, shard,
                                 rng("scenes"), seed=seed, root=root, log=log)  # fmt: skip
    vrng = rng("views")
    refs = {str(r["scene_id"]): render_reference(r.to_dict(), tsim, vrng, backend, root) for _, r in scenes.iterrows()}
    views = pd.DataFrame([v for v, _ in refs.values()], columns=SV.VIEW_SCHEMA.names)
    if models:
        cands = gm_stages.generate_gm(scenes, views, tsim, rng("gm"), models=models, gm=gm, log=log)
    else:  # no GM (tests): the random source around the reference cloud stands in
        from pipeline.grasping.generative.sources import generate_random

        cands = generate_random(scenes, views, tsim, rng("gm"))
    cands["view"] = np.int32(-1)
    if len(cands):
        fz = feasible(cands, Feasibility.from_config(trial["feasibility"]))
        cands = pd.concat([cands.reset_index(drop=True), fz], axis=1)
    else:
        cands = cands.assign(feasible=pd.Series(dtype=bool), table_margin_m=pd.Series(dtype=float),
                             in_workspace=pd.Series(dtype=bool))  # fmt: skip
    rngs = {m: rng("rank", m) for m in methods}
    picks = []
    for sid, (v, _) in refs.items():
        sub = cands[cands["scene_id"] == sid].reset_index(drop=True)
        picks += pick(sub, v, sub["feasible"].to_numpy(bool) if len(sub) else np.zeros(0, bool), methods, rngs)
    picks = pd.DataFrame(picks, columns=PICK_SCHEMA.names)
    ctx = McapLog(mcap_path, metadata=metadata) if mcap_path is not None else None
    if ctx is not None:
        with ctx as mcap:
            outcomes = execute(scenes, cands, picks, tsim, mcap, refs, float(trial["mcap_rate_hz"]), threads, root, log)
    else:
        outcomes = execute(scenes, cands, picks, tsim, None, None, threads=threads, root=root, log=log)
    outcomes = outcomes.merge(scenes[["scene_id", "object_id", "class_name"]], on="scene_id", how="left")
    log.info("shard %d: %d scenes, %d candidates (%.0f %% feasible); success by method: %s", shard, len(scenes),
             len(cands), 100 * float(cands["feasible"].mean()) if len(cands) else 0.0,
             outcomes.groupby("method")["success"].mean().round(3).to_dict())  # fmt: skip
    return {"scenes": scenes, "views": views, "candidates": cands, "outcomes": outcomes[TRIAL_OUTCOME_SCHEMA.names]}
