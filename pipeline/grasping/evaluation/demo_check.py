"""The demonstrations checked as a user would (Section 5.2.5's ten example grasps): each recorded demonstration
re-executed on its own object, in its own settled scene, under small pose noise, through the grasp executor
(`pipeline.sim.rollout`, full length as the demonstrator ran it).

A trial moves the object by (dx, dy) ~ U(-`pos_noise_m`, +`pos_noise_m`) and turns it about the vertical through
its settled position by dyaw ~ U(-`yaw_noise_deg`, +`yaw_noise_deg`): how far a person re-placing the object by hand
lands from the demonstrated pose. It is run as the equivalent hand motion: the demonstration's waypoints moved by
the inverse transform (`pipeline.grasping.generative.demo_robustness.perturb_waypoints`, which the demonstrator's
search uses too, with its own draw). The table, gravity and the vertical lift are unchanged by a horizontal
translation and a turn about the vertical, so the hand-object motion is the same as moving the object (and a
utensil's cup with it), and one settled scene runs all of a demonstration's trials in one batch.

Per demonstration (`check_table`): the nominal replay's outcome, `successes` of `trials` (the executor's `success`)
with the 95 % Wilson interval, `clean_successes` (also no table contact and no contact at waypoint 0, as the
demonstrator required), and the failures by reason (`pipeline.grasping.evaluation.failures.failure_reason`:
no_contact, off_table, slipped_in_lift, lost_in_hold; a table-contact trial counted by its outcome).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from pipeline.core.stats import wilson
from pipeline.grasping.evaluation import failures as FL
from pipeline.grasping.generative import demonstration as DEMO
from pipeline.grasping.generative import grasp_types as GT
from pipeline.grasping.generative.demo_robustness import draw_noise, perturb_waypoints
from pipeline.sim import hand as H
from pipeline.sim import rollout as R
from pipeline.sim import scenes as S
from pipeline.sim.catalog import object_source


def run_demo(
    demo: Mapping[str, Any],
    dxy: np.ndarray,
    dyaw: np.ndarray,
    executor: R.Executor,
    root: str | Path = ".",
    physics: Mapping[str, Any] | None = None,
    hand_settings: H.HandSettings | None = None,
    timing: R.Timing | None = None,
) -> pd.DataFrame:
    """Outcomes of the nominal replay (row 0) and of the perturbed trials (rows 1..N) of one demonstration, in its
    rebuilt scene (`demonstration.replay`'s)."""
    row = DEMO.scene_of(demo)
    scene = S.build_scene(row, object_source(row, root), physics=physics, hand_settings=hand_settings)
    base = S.initial_state(scene, settle_s=float(demo["settle_s"]))
    centre = np.asarray(demo["object_pos"], float)  # the settled object frame (DEMO_SCHEMA)
    w = perturb_waypoints(demo["waypoints"], centre, np.vstack([[0.0, 0.0], dxy]), np.concatenate([[0.0], dyaw]))
    c = np.asarray(demo["close_ctrl"], float).reshape(1, H.NCTRL)
    out = executor.run(scene, w, c, timing or R.Timing(), base_state=base).outcomes
    out["trial"] = np.arange(len(out))
    out["dx_m"], out["dy_m"] = np.r_[0.0, dxy[:, 0]], np.r_[0.0, dxy[:, 1]]
    out["dyaw_deg"] = np.degrees(np.r_[0.0, dyaw])
    return out


def check_table(trials: pd.DataFrame, need: float) -> pd.DataFrame:
    """Per demonstration (grasp_type, object_id) from its trials' outcomes (trial 0 = the nominal replay): the
    module docstring's columns."""
    rows = []
    for (gt, obj), g in trials.groupby(["grasp_type", "object_id"], sort=False):
        nominal, noisy = g[g["trial"] == 0], g[g["trial"] > 0]
        n = len(noisy)
        ok = (noisy["outcome"] == "success").to_numpy()
        clean = ok & ~noisy["table_collision"].to_numpy(bool) & ~noisy["start_contact"].to_numpy(bool)
        lo, hi = wilson(int(ok.sum()), n)
        # a table-contact trial by its outcome: a user sees it lift or not
        why = FL.failure_reason(noisy.assign(counted=True), need)
        row = {"grasp_type": gt, "object_id": obj, "nominal_success": bool((nominal["outcome"] == "success").all()),
               "trials": n, "successes": int(ok.sum()), "success": ok.mean() if n else np.nan,
               "success_lo": lo, "success_hi": hi, "clean_successes": int(clean.sum()),
               "table_contact": int(noisy["table_collision"].sum()), "start_contact": int(noisy["start_contact"].sum()),
               "unstable": int((noisy["outcome"] == "unstable").sum())}  # fmt: skip
        row.update({f: int((why[noisy["outcome"] != "unstable"] == f).sum()) for f in FL.FAILURES})
        push = noisy["close_push_m"].to_numpy(float)
        row["median_close_push_mm"] = (
            1000 * float(np.median(push[np.isfinite(push)])) if np.isfinite(push).any() else np.nan
        )
        rows.append(row)
    return pd.DataFrame(rows)


def check_demonstrations(
    demos: pd.DataFrame,
    cfg: Mapping[str, Any],
    seed: int,
    root: str | Path = ".",
    physics: Mapping[str, Any] | None = None,
    hand_settings: H.HandSettings | None = None,
    timing: R.Timing | None = None,
    threads: int = 2,
) -> pd.DataFrame:
    """Every found demonstration's trials (`run_demo`), seeded per demonstration by (seed, grasp type index), so
    one demonstration's trials do not depend on the others'. `cfg`: trials, pos_noise_m, yaw_noise_deg."""
    out = []
    with R.Executor(threads) as ex:
        for _, d in demos[demos["found"].astype(bool)].iterrows():
            rng = np.random.default_rng([int(seed), int(d["grasp_type_index"])])
            dxy, dyaw = draw_noise(rng, int(cfg["trials"]), float(cfg["pos_noise_m"]), float(cfg["yaw_noise_deg"]))
            o = run_demo(d, dxy, dyaw, ex, root, physics, hand_settings, timing)
            o["grasp_type"], o["object_id"] = str(d["grasp_type"]), str(d["object_id"])
            out.append(o)
    return pd.concat(out, ignore_index=True) if out else pd.DataFrame()


def recorded_facts(demos: pd.DataFrame) -> pd.DataFrame:
    """Per found demonstration, what it recorded: the links touching the object at the grip, whether they make its
    type's grasp (`GraspType.grip_matches`: the demonstration is the type it is stored as, 5.2.5's descriptions),
    and the share of the demonstrator's own re-placement trials it succeeded in (NaN for a table without it)."""
    found = demos[demos["found"].astype(bool)]
    share = found["robust_success"] if "robust_success" in found else pd.Series(np.nan, index=found.index)
    return pd.DataFrame({"grasp_type": found["grasp_type"].astype(str), "object_id": found["object_id"].astype(str),
                         "grip_links": [" ".join(sorted(set(c))) for c in found["contact_links"]],
                         "type_contacts": [GT.grasp_type(t).grip_matches(list(c)) for t, c in
                                           zip(found["grasp_type"], found["contact_links"])],
                         "search_robust": share.astype(float).to_numpy()})  # fmt: skip


def markdown_view(table: pd.DataFrame, target: float) -> pd.DataFrame:
    """Percentages and the target verdict per demonstration."""
    rows = []
    for _, r in table.iterrows():
        fails = ", ".join(f"{f.replace('_', ' ')} {r[f]}" for f in FL.FAILURES if r[f])
        rows.append({"grasp type": r["grasp_type"], "object": r["object_id"],
                     "nominal": "success" if r["nominal_success"] else "failure",
                     "success n": f"{r['successes']}/{r['trials']}",
                     "success % (95 % CI)": f"{100 * r['success']:.0f} ({100 * r['success_lo']:.0f}-"
                                            f"{100 * r['success_hi']:.0f})",
                     "clean n": f"{r['clean_successes']}/{r['trials']}", "table contact": r["table_contact"],
                     **({"type's contacts": {True: "yes", False: "NO"}.get(r["type_contacts"], "-"),
                         "search share": "-" if pd.isna(r["search_robust"]) else f"{100 * r['search_robust']:.0f} %"} if "type_contacts" in r else {}),
                     "failures": fails or "-", "median push while closing, mm": f"{r['median_close_push_mm']:.1f}",
                     f">= {100 * target:.0f} %": "yes" if r["success"] >= target else "NO"})  # fmt: skip
    return pd.DataFrame(rows)
