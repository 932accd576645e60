"""Paired A/B of two GM settings (`grasping.gm` overrides) on the test scenes of a finished run (`--split train`
to choose a setting on other scenes than those that confirm it): does a change to the generative model keep, lose
or raise its success?

Per scene, each arm generates on the scene's reference cloud with the run's models (learned afresh from the run's
demonstrations when an arm changes a learning setting, `runs.run_models`) and `grasping.gm` plus its own
overrides, from the same seed (`rng_for(seed, "ab_gm", scene_id)`), and selects `--per-scene` candidates by the
two-stage selection of 5.2.5; the real executor (`pipeline.sim.stages.run_rollouts`, early exit as in the DAG)
runs each arm's selection in the scene's settled state.  Per class and arm: success over all executed (table
contacts as failures), over counted, and top-1 (the arm's highest-ranked selected candidate); the paired per-scene
differences (B - A) with bootstrap 95 % intervals over scenes, and top-1's discordant pairs with McNemar's exact
p.  Rows are saved after every scene (`--out`), so a cut-off run keeps what it did (`--summarise-only` reads them).

    .venv/bin/python benchmarks/ab_gm.py --run RUN --a '{"query_sampler": "stream"}' --b '{}' [--scenes 80]
                                         [--per-scene 20] [--threads 2] [--out /tmp/ab_gm] [--split test] [--first 0]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from scipy import stats  # noqa: E402

from benchmarks.runs import read_stage, run_config, run_models  # noqa: E402
from pipeline.core.seeds import rng_for  # noqa: E402
from pipeline.grasping.generative import generation as GN  # noqa: E402
from pipeline.grasping.generative import model as G  # noqa: E402
from pipeline.grasping.generative import stages as gm_stages  # noqa: E402
from pipeline.sim import stages as SS  # noqa: E402

ARMS = ("A", "B")


def run(args) -> pd.DataFrame:
    run_dir = Path(args.run)
    cfg = run_config(run_dir)
    scenes, views = read_stage(run_dir, "scenes", args.split), read_stage(run_dir, "views", args.split)
    params = {arm: G.GMParams.from_config({**cfg["grasping"]["gm"], **json.loads(over)})
              for arm, over in zip(ARMS, (args.a, args.b))}  # fmt: skip
    models = {arm: run_models(run_dir, params[arm]) for arm in ARMS}  # learned afresh for a learning setting
    sim = {**cfg["sim"], "threads": args.threads, "mcap": {**cfg["sim"]["mcap"], "grasps_per_shard": 0}}
    refs = views[views["reference"]].set_index("scene_id")
    out_dir = Path(args.out)
    out_dir.mkdir(parents=True, exist_ok=True)
    rows = []
    for _, row in scenes.iloc[args.first : args.first + args.scenes].iterrows():
        sid = str(row["scene_id"])
        radii = {params[arm].feature_radius for arm in ARMS}  # the surface features once per radius, not per arm
        clouds = {r: gm_stages.view_cloud(refs.loc[sid], r)[1] for r in radii}
        for arm in ARMS:
            p = params[arm]
            cloud = clouds[p.feature_radius]
            if cloud is None:
                break
            c0 = time.process_time()
            g = GN.generate(models[arm], cloud, rng_for(int(cfg["seed"]), "ab_gm", sid), p, n_select=args.per_scene)
            cpu = time.process_time() - c0
            cands = GN.candidates_table(sid, g, selected_only=True)
            cands["candidate_id"] = cands["rank"].to_numpy(np.int32)
            out = SS.run_rollouts(scenes[scenes["scene_id"] == sid], cands, sim, out_dir / "none.mcap", root=run_dir)
            out["rank"], out["arm"], out["gen_cpu_s"] = out["candidate_id"], arm, cpu
            rows.append(out)
        pd.concat(rows, ignore_index=True).to_parquet(out_dir / "rows.parquet")
        done = pd.concat(rows[-2:])
        print(f"{sid} {row['class_name']}: " + ", ".join(
            f"{a} {int((d.success & d.counted).sum())}/{len(d)} ({d.gen_cpu_s.iloc[0]:.1f} s)"
            for a, d in done.groupby("arm")), flush=True)  # fmt: skip
    return pd.concat(rows, ignore_index=True)


def summarise(rows: pd.DataFrame, seed: int = 0, n_boot: int = 2000) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    per_scene = []
    for (sid, cls), d in rows.groupby(["scene_id", "class_name"]):
        if set(d["arm"]) != set(ARMS):
            continue
        rec = {"scene_id": sid, "class_name": cls}
        for arm in ARMS:
            a = d[d["arm"] == arm].sort_values("rank")
            win = a["success"] & a["counted"]
            rec[f"{arm}_n"], rec[f"{arm}_counted"], rec[f"{arm}_succ"] = len(a), int(a["counted"].sum()), int(win.sum())
            rec[f"{arm}_top1"] = bool(win.iloc[0]) if len(a) else False
            rec[f"{arm}_cpu"] = float(a["gen_cpu_s"].iloc[0])
        per_scene.append(rec)
    ps = pd.DataFrame(per_scene)
    out = []
    for cls, d in [*ps.groupby("class_name"), ("Total", ps)]:
        rec = {"class": cls, "scenes": len(d)}
        for arm in ARMS:
            n, c = d[f"{arm}_n"].sum(), d[f"{arm}_counted"].sum()
            rec[f"{arm} succ/all %"] = 100 * d[f"{arm}_succ"].sum() / max(n, 1)
            rec[f"{arm} succ/counted %"] = 100 * d[f"{arm}_succ"].sum() / max(c, 1)
            rec[f"{arm} top-1 %"] = 100 * d[f"{arm}_top1"].mean()
        diff = d["B_succ"] / d["B_n"].clip(lower=1) - d["A_succ"] / d["A_n"].clip(lower=1)
        t1 = d["B_top1"].astype(float) - d["A_top1"].astype(float)
        idx = rng.integers(0, len(d), (n_boot, len(d)))
        for name, v in (("d succ/all", diff.to_numpy()), ("d top-1", t1.to_numpy())):
            lo, hi = np.percentile(v[idx].mean(axis=1), [2.5, 97.5])
            rec[name] = f"{100 * v.mean():+.1f} ({100 * lo:+.1f}, {100 * hi:+.1f})"
        b, c = int((t1 > 0).sum()), int((t1 < 0).sum())
        rec["top-1 b/c"] = f"{b}/{c}"
        rec["McNemar p"] = stats.binomtest(b, b + c).pvalue if b + c else 1.0
        out.append(rec)
    table = pd.DataFrame(out)
    table.attrs["cpu"] = {arm: float(ps[f"{arm}_cpu"].mean()) for arm in ARMS}
    return table


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--run", required=True)
    ap.add_argument("--a", default="{}", help="arm A's grasping.gm overrides (JSON)")
    ap.add_argument("--b", default="{}", help="arm B's grasping.gm overrides (JSON)")
    ap.add_argument("--scenes", type=int, default=80)
    ap.add_argument("--first", type=int, default=0, help="skip this many scenes (a second, disjoint set)")
    ap.add_argument("--split", default="test", help="the run's scenes to use: test, or train to choose a setting")
    ap.add_argument("--per-scene", type=int, default=20)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--out", default="/tmp/ab_gm")
    ap.add_argument("--summarise-only", action="store_true")
    args = ap.parse_args()
    rows = pd.read_parquet(Path(args.out) / "rows.parquet") if args.summarise_only else run(args)
    table = summarise(rows)
    print(f"A = {args.a}, B = {args.b}")
    print(table.round(3).to_markdown(index=False))
    cpu = table.attrs["cpu"]
    print(f"\nrollouts {len(rows)}; GM generation CPU s per scene: A {cpu['A']:.2f}, B {cpu['B']:.2f}")


if __name__ == "__main__":
    main()
