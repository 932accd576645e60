"""How GM's closing should drive the fingers, per grasp type: the closing targets (the grip configuration moved
`squeeze_rad` along each flexed joint's demonstrated closing direction, `generation.waypoints_for`) re-executed
with another squeeze, or with only some joints squeezed, on the same grasps of a finished run.

Per grasp type, `--per-type` counted GM grasps of the run's `--split` scenes (drawn with seed 0, whatever their
outcome) are executed by the real executor (`pipeline.sim.stages.run_rollouts`) once per variant: `squeeze=X`
(every squeezed joint X rad from the grip), `joints=NAME` (the run's targets on the joints of `JOINT_SETS[NAME]`,
the grip's on the others), `gm=KEY:VALUE[,KEY:VALUE]` (GM's own `generation.closing_targets` under the run's
`grasping.gm` with those keys changed, e.g. `gm=squeeze_joints:closing`), `demo` (the grip plus the
demonstration's own servo error at its grip, closing targets minus the measured grip configuration), and `run`
(the run's own targets, the paired reference, always included); everything
else (waypoints, scene, settled state) is the run's.  Prints per type and variant: successes, and the paired gain
and loss against `run`.  Choose on the training split; check a choice on the test scenes with `ab_gm.py`.

    .venv/bin/python benchmarks/sweep_squeeze.py --run RUN [--split train] [--per-type 50]
        [--variant squeeze=0.25 squeeze=0.5 squeeze=1.5 joints=no_abduction joints=flexion gm=squeeze_joints:closing
         demo] [--out /tmp/sweep]
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from benchmarks.runs import parse_settings, read_stage, run_config  # noqa: E402
from pipeline.grasping.generative import generation as GN  # noqa: E402
from pipeline.grasping.generative import model as G  # noqa: E402
from pipeline.grasping.generative import stages as gm_stages  # noqa: E402
from pipeline.sim import hand as H  # noqa: E402
from pipeline.sim import stages as SS  # noqa: E402

#: Joint sets for `joints=NAME`: the fingers' flexion (J2, and J1 = the coupled J1 + J0) with the thumb's joints
#: but its rotation (THJ4), or with the thumb's two distal flexions only.  Finger abduction (J3, LFJ4) and the
#: thumb's rotation are held at the grip.
_FINGER_FLEX = [a for a in H.ACTUATORS if a[:2] in ("FF", "MF", "RF", "LF") and a[2:] in ("J2", "J1")]
JOINT_SETS = {
    "no_abduction": _FINGER_FLEX + ["THJ3", "THJ2", "THJ1", "THJ0"],
    "flexion": _FINGER_FLEX + ["THJ1", "THJ0"],
}


def rebuilt(cands: pd.DataFrame, variant: str, gm: dict | None = None, models: dict | None = None) -> pd.DataFrame:
    """The candidates with the closing targets of `variant` (module docstring); `gm` the run's `grasping.gm`
    settings and `models` its models by id (for `gm=` and `demo`)."""
    lo_hi = H.ctrl_range()
    grip = np.stack([np.asarray(w, float).reshape(-1, H.NWAYPOINT)[-1, H.CTRL] for w in cands["waypoints"]])
    close = np.stack([np.asarray(c, float) for c in cands["close_ctrl"]])
    kind, _, value = variant.partition("=")
    if kind == "run":
        new = close
    elif kind == "squeeze":
        direction = np.where(np.abs(close - grip) > 1e-9, np.sign(close - grip), 0.0)
        new = np.clip(grip + float(value) * direction, lo_hi[:, 0], lo_hi[:, 1])
    elif kind == "joints" and value in JOINT_SETS:
        new = np.where(np.isin(np.array(H.ACTUATORS), JOINT_SETS[value])[None], close, grip)
    elif kind in ("gm", "demo") and models is not None:
        params = G.GMParams.from_config({**(gm or {}), **parse_settings(value.split(","))}) if kind == "gm" else None
        new = close.copy()
        for mid in np.unique(cands["model_id"]):
            sel = np.flatnonzero(cands["model_id"].to_numpy() == mid)
            mod = models[mid]
            if kind == "gm":
                new[sel] = GN.closing_targets(mod, grip[sel], params)
            else:
                new[sel] = np.clip(grip[sel] + (mod.close_ctrl - mod.grip_ctrl)[None], lo_hi[:, 0], lo_hi[:, 1])
    else:
        raise SystemExit(f"--variant {variant!r}: run, squeeze=X, joints={'|'.join(JOINT_SETS)}, gm=K:V or demo")
    out = cands.copy()
    out["close_ctrl"] = list(new)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--run", required=True)
    ap.add_argument("--split", default="train")
    ap.add_argument("--per-type", type=int, default=50)
    ap.add_argument("--variant", nargs="+", default=["squeeze=0.25", "squeeze=0.5", "squeeze=1.5"])
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--out", default="/tmp/sweep_squeeze")
    args = ap.parse_args()
    run_dir = Path(args.run)
    cfg = run_config(run_dir)
    scenes, cands = read_stage(run_dir, "scenes", args.split), read_stage(run_dir, "candidates", args.split)
    rolls = read_stage(run_dir, "rollouts", args.split)[["scene_id", "candidate_id", "counted", "success"]]
    cands = cands.merge(rolls, on=["scene_id", "candidate_id"])
    cands = cands[cands["counted"]]
    rng = np.random.default_rng(0)
    picked = pd.concat([d.iloc[rng.permutation(len(d))[: args.per_type]] for _, d in cands.groupby("grasp_type")])
    sim = {**cfg["sim"], "threads": args.threads, "mcap": {**cfg["sim"]["mcap"], "grasps_per_shard": 0}}
    out_dir = Path(args.out)
    out_dir.mkdir(parents=True, exist_ok=True)
    rows = []
    variants = ["run", *[v for v in args.variant if v != "run"]]
    models = {m.model_id: m for m in gm_stages.load_models(run_dir / "results" / "grasping" / "gm" / "models")}
    for sq in variants:
        c = rebuilt(picked.drop(columns=["counted", "success"]), sq, cfg["grasping"]["gm"], models)
        for sid, d in c.groupby("scene_id"):
            out = SS.run_rollouts(scenes[scenes["scene_id"] == sid], d, sim, out_dir / "none.mcap", root=run_dir)
            out["variant"] = sq
            rows.append(out.merge(d[["scene_id", "candidate_id", "grasp_type"]], on=["scene_id", "candidate_id"],
                                  suffixes=("_r", "")))  # fmt: skip
        pd.concat(rows, ignore_index=True).to_parquet(out_dir / "rows.parquet")
        print(f"{sq}: done", flush=True)
    r = pd.concat(rows, ignore_index=True)
    r["win"] = r["success"] & r["counted"]
    wide = r.pivot_table(index=["grasp_type", "scene_id", "candidate_id"], columns="variant", values="win")
    table = []
    for t, d in [*wide.groupby(level="grasp_type"), ("Total", wide)]:
        rec = {"type": t, "grasps": len(d)}
        for sq in variants:
            gain = int(((d[sq] > 0) & (d["run"] == 0)).sum())
            loss = int(((d[sq] == 0) & (d["run"] > 0)).sum())
            rec[sq] = f"{int(d[sq].sum())} (+{gain}/-{loss})"
        table.append(rec)
    print(pd.DataFrame(table).to_markdown(index=False))


if __name__ == "__main__":
    main()
