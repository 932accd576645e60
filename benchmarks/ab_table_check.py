"""Paired A/B of GM's table check (`grasping.gm.table_check`: "grip", the objective's table term only, against
"path", which also leaves out of the 5.2.5 selection every survivor whose hand comes below the table anywhere
along its executed path; `pipeline.grasping.generative.support`) on the test scenes of a finished run.

One generation per scene (the finished run's models, views and `grasping.gm`; seed `rng_for(seed, "ab_table_check",
scene_id)`): the check runs after annealing and draws nothing, so both arms select from the same survivors, and
generating twice with the same seed would give the same two selections.  Each arm's `sim.candidates_per_scene`
selected candidates are executed by the real executor (`pipeline.sim.stages.run_rollouts`; a candidate in both
selections once).  Per class and arm: table-contact share, success over all executed (ignored ones as failures) and
over counted, top-1 (the arm's highest-ranked selected candidate; a table contact is a failure); paired over scenes
with bootstrap intervals.  Rows are saved after every scene (`--out`), so a cut-off run keeps what it did.

    .venv/bin/python benchmarks/ab_table_check.py --run /work/final [--scenes 80] [--out /tmp/ab_table_check] [--clearance M]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from benchmarks.runs import read_stage, run_config  # noqa: E402
from pipeline.core.seeds import rng_for  # noqa: E402
from pipeline.grasping.generative import generation as GN  # noqa: E402
from pipeline.grasping.generative import model as G  # noqa: E402
from pipeline.grasping.generative import stages as gm_stages  # noqa: E402
from pipeline.sim import stages as SS  # noqa: E402

ARMS = ("grip", "path")


def run(args) -> pd.DataFrame:
    run_dir = Path(args.run)
    cfg = run_config(run_dir)
    res = run_dir / "results" / "grasping"
    scenes, views = read_stage(run_dir, "scenes"), read_stage(run_dir, "views")
    models = gm_stages.load_models(res / "gm" / "models")
    gm = {**cfg["grasping"]["gm"], "table_check": "path"}
    if args.clearance is not None:
        gm["table_clearance"] = args.clearance
    params = G.GMParams.from_config(gm)
    sim = {**cfg["sim"], "mcap": {**cfg["sim"]["mcap"], "grasps_per_shard": 0}}
    n_select = int(sim["candidates_per_scene"])
    refs = views[views["reference"]].set_index("scene_id")
    out_dir = Path(args.out)
    out_dir.mkdir(parents=True, exist_ok=True)
    rows = []
    for _, row in scenes.head(args.scenes).iterrows():
        sid = str(row["scene_id"])
        t0 = time.perf_counter()
        _, cloud = gm_stages.view_cloud(refs.loc[sid], params.feature_radius)
        if cloud is None:
            continue
        g = GN.generate(models, cloud, rng_for(int(cfg["seed"]), "ab_table_check", sid), params, n_select=n_select)
        t_gen = time.perf_counter() - t0
        picked = {}
        for arm in ARMS:
            clear = g.path_clearance if arm == "path" else np.full(len(g), np.inf)
            ok = GN.selectable(g.below_table, clear, params)
            picked[arm] = GN.select_two_stage(
                g.log_likelihood, g.grasp_type_index, n_select, params.n_types, params.global_fraction, ok
            )
        union = (picked["grip"] != "") | (picked["path"] != "")
        gu = dataclasses.replace(g, selection_stage=np.where(union, "union", ""))
        cands = GN.candidates_table(sid, gu, selected_only=True)
        cands["candidate_id"] = cands["rank"].to_numpy(np.int32)
        out = SS.run_rollouts(scenes[scenes["scene_id"] == sid], cands, sim, out_dir / "none.mcap", root=run_dir)
        out["rank"] = out["candidate_id"]
        out["clearance_m"] = g.path_clearance[out["rank"].to_numpy()]
        for arm in ARMS:
            out["in_" + arm] = picked[arm][out["rank"].to_numpy()] != ""
        out["gen_s"] = t_gen
        rows.append(out)
        pd.concat(rows, ignore_index=True).to_parquet(out_dir / "rows.parquet")
        print(f"{sid} {row['class_name']}: {len(out)} executed, {t_gen:.1f} s generation", flush=True)
    return pd.concat(rows, ignore_index=True)


def summarise(rows: pd.DataFrame, seed: int = 0, n_boot: int = 2000) -> pd.DataFrame:
    """Per class (and Total), per arm: executed, table share, success / all, success / counted, top-1; and the
    paired per-scene difference (path - grip) of success / all and top-1 with bootstrap 95 % intervals."""
    rng = np.random.default_rng(seed)
    per_scene = []
    for (sid, cls), d in rows.groupby(["scene_id", "class_name"]):
        rec = {"scene_id": sid, "class_name": cls}
        for arm in ARMS:
            a = d[d["in_" + arm]].sort_values("rank")
            win = a["success"] & a["counted"]
            rec[f"{arm}_n"] = len(a)
            rec[f"{arm}_table"] = int(a["table_collision"].sum())
            rec[f"{arm}_succ"] = int(win.sum())
            rec[f"{arm}_counted"] = int(a["counted"].sum())
            rec[f"{arm}_top1"] = bool(win.iloc[0]) if len(a) else False
        per_scene.append(rec)
    ps = pd.DataFrame(per_scene)
    out = []
    for cls, d in [*ps.groupby("class_name"), ("Total", ps)]:
        rec = {"class": cls, "scenes": len(d)}
        for arm in ARMS:
            n, c = d[f"{arm}_n"].sum(), d[f"{arm}_counted"].sum()
            rec[f"{arm} table %"] = 100 * d[f"{arm}_table"].sum() / max(n, 1)
            rec[f"{arm} succ/all %"] = 100 * d[f"{arm}_succ"].sum() / max(n, 1)
            rec[f"{arm} succ/counted %"] = 100 * d[f"{arm}_succ"].sum() / max(c, 1)
            rec[f"{arm} top-1 %"] = 100 * d[f"{arm}_top1"].mean()
        diff = d["path_succ"] / d["path_n"].clip(lower=1) - d["grip_succ"] / d["grip_n"].clip(lower=1)
        t1 = d["path_top1"].astype(float) - d["grip_top1"].astype(float)
        idx = rng.integers(0, len(d), (n_boot, len(d)))
        for name, v in (("d succ/all", diff.to_numpy()), ("d top-1", t1.to_numpy())):
            boots = v[idx].mean(axis=1)
            lo, hi = np.percentile(boots, [2.5, 97.5])
            rec[name] = f"{100 * v.mean():+.1f} ({100 * lo:+.1f}, {100 * hi:+.1f})"
        rec["top-1 b/c"] = f"{int((t1 > 0).sum())}/{int((t1 < 0).sum())}"
        out.append(rec)
    return pd.DataFrame(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--run", default="/work/final")
    ap.add_argument("--scenes", type=int, default=80)
    ap.add_argument("--out", default="/tmp/ab_table_check")
    ap.add_argument("--clearance", type=float, default=None, help="the path arm's table_clearance, m (default: GM's)")
    ap.add_argument("--summarise-only", action="store_true")
    args = ap.parse_args()
    rows = pd.read_parquet(Path(args.out) / "rows.parquet") if args.summarise_only else run(args)
    table = summarise(rows)
    print(table.round(1).to_markdown(index=False))
    print(f"\nrollouts {len(rows)}; GM generation {rows.groupby('scene_id')['gen_s'].first().mean():.1f} s per scene")


if __name__ == "__main__":
    main()
