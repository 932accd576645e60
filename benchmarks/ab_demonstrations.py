"""Paired A/B of GM's demonstrations (docs/demonstration.md, "Robust to re-placement"): GM learned from one set of
demonstrations against GM learned from another, on the test scenes of a finished run.

Each arm is a folder of GM models (`learn_generative`'s npz files). Per scene and arm: one generation on the
scene's reference cloud with the finished run's `grasping.gm` and the same seed (`rng_for(seed,
"ab_demonstrations", scene_id)`), the 5.2.5 two-stage selection of `--select` candidates, all of them executed
by the real executor (`pipeline.sim.stages.run_rollouts`). Rows are saved after every scene (`--out`/<arm>), so a
cut-off run keeps what it did; run the two arms as two processes, then `--summarise A B`: per class and arm,
success over all executed (ignored ones as failures) and top-1 (the highest-ranked selected candidate), the
paired per-scene difference (B - A) with 95 % bootstrap intervals over scenes, top-1 b/c (B wins / A wins) and
the exact McNemar p of top-1.

    .venv/bin/python benchmarks/ab_demonstrations.py --run /work/final2 --models DIR --arm NAME [--out /tmp/ab_demos]
    .venv/bin/python benchmarks/ab_demonstrations.py --out /tmp/ab_demos --summarise current redone

Cheaper, with the run's own generation procedure (`--shard K`, one process per test shard): the arm with the run's
models reproduces the run's candidates, so the run's rollouts are that arm (`--summarise run redone`).
"""

from __future__ import annotations

import argparse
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
from pipeline.core.formats import read_parquet  # noqa: E402
from pipeline.core.seeds import rng_for  # noqa: E402
from pipeline.grasping.evaluation import mcnemar as MC  # noqa: E402
from pipeline.grasping.generative import generation as GN  # noqa: E402
from pipeline.grasping.generative import model as G  # noqa: E402
from pipeline.grasping.generative import stages as gm_stages  # noqa: E402
from pipeline.sim import stages as SS  # noqa: E402


def run(args) -> pd.DataFrame:
    run_dir = Path(args.run)
    cfg = run_config(run_dir)
    scenes, views = read_stage(run_dir, "scenes"), read_stage(run_dir, "views")
    models = gm_stages.load_models(args.models)
    params = G.GMParams.from_config(cfg["grasping"]["gm"])
    sim = {**cfg["sim"], "mcap": {**cfg["sim"]["mcap"], "grasps_per_shard": 0}}
    refs = views[views["reference"]].set_index("scene_id")
    out_dir = Path(args.out) / args.arm
    out_dir.mkdir(parents=True, exist_ok=True)
    rows = []
    for _, row in scenes.head(args.scenes).iterrows():
        sid = str(row["scene_id"])
        t0 = time.perf_counter()
        _, cloud = gm_stages.view_cloud(refs.loc[sid], params.feature_radius)
        if cloud is None:
            continue
        g = GN.generate(
            models, cloud, rng_for(int(cfg["seed"]), "ab_demonstrations", sid), params, n_select=args.select
        )
        t_gen = time.perf_counter() - t0
        cands = GN.candidates_table(sid, g, selected_only=True)
        cands["candidate_id"] = cands["rank"].to_numpy(np.int32)
        out = SS.run_rollouts(scenes[scenes["scene_id"] == sid], cands, sim, out_dir / "none.mcap", root=run_dir)
        out["rank"] = out["candidate_id"]
        out = out.merge(cands[["candidate_id", "grasp_type"]], on="candidate_id", how="left")
        out["gen_s"] = t_gen
        rows.append(out)
        pd.concat(rows, ignore_index=True).to_parquet(out_dir / "rows.parquet")
        print(f"{sid} {row['class_name']}: {len(out)} executed, {t_gen:.1f} s generation", flush=True)
    return pd.concat(rows, ignore_index=True)


def run_shard(args) -> None:
    """The finished run's own generation procedure on one test shard (`generate_grasps[test, shard]`'s generator
    and `sim.candidates_per_scene`, scene by scene in its order), with `--models`: with the run's models this
    gives the run's candidates, so the run's rollouts are the other arm. Executes the `--select` highest-ranked
    candidates of every scene first, then (`--rest`) the others."""
    run_dir = Path(args.run)
    cfg = run_config(run_dir)
    res = run_dir / "results" / "grasping"
    scenes = read_parquet(res / "scenes" / "test" / f"{args.shard}.parquet")
    views = read_parquet(res / "views" / "test" / f"{args.shard}.parquet")
    models = gm_stages.load_models(args.models)
    sim = {**cfg["sim"], "mcap": {**cfg["sim"]["mcap"], "grasps_per_shard": 0}}
    rng = rng_for(int(cfg["seed"]), "generate_grasps", "test", int(args.shard))
    out_dir = Path(args.out) / args.arm
    out_dir.mkdir(parents=True, exist_ok=True)
    cands, rows = [], []
    scenes = scenes.head(args.scenes)
    for i in range(len(scenes)):
        t0 = time.perf_counter()
        c = gm_stages.generate_gm(scenes.iloc[i : i + 1], views, sim, rng, models=models, gm=cfg["grasping"]["gm"])
        cands.append(c)
        pd.concat(cands, ignore_index=True).to_parquet(out_dir / f"candidates_{args.shard}.parquet")
        print(f"{scenes.iloc[i]['scene_id']}: {len(c)} candidates, {time.perf_counter() - t0:.1f} s", flush=True)
    cands = pd.concat(cands, ignore_index=True)
    top = cands.groupby("scene_id")["rank"].rank(method="first") <= args.select
    for part, name in ((cands[top], "top"), (cands[~top], "rest")):
        if name == "rest" and not args.rest:
            break
        out = SS.run_rollouts(scenes, part, sim, out_dir / "none.mcap", root=run_dir)
        out = out.merge(part[["scene_id", "candidate_id", "rank"]], on=["scene_id", "candidate_id"], how="left")
        rows.append(out)
        pd.concat(rows, ignore_index=True).to_parquet(out_dir / f"rows_{args.shard}.parquet")
        print(f"executed {name}: {len(out)}", flush=True)


def run_rows(run_dir: Path) -> pd.DataFrame:
    """The finished run's test rollouts with each candidate's rank (the arm of its own models)."""
    r, c = read_stage(run_dir, "rollouts"), read_stage(run_dir, "candidates")
    return r.merge(c[["scene_id", "candidate_id", "rank"]], on=["scene_id", "candidate_id"], how="left")


def top_ranked(rows: pd.DataFrame, n: int) -> pd.DataFrame:
    """The n highest-ranked executed candidates of every scene."""
    return rows[rows.groupby("scene_id")["rank"].rank(method="first") <= n]


def per_scene(rows: pd.DataFrame) -> pd.DataFrame:
    """Per scene: executed, successes (counted and successful), top-1 success."""
    out = []
    for (sid, cls), d in rows.groupby(["scene_id", "class_name"]):
        d = d.sort_values("rank")
        win = (d["success"] & d["counted"]).to_numpy()
        out.append({"scene_id": sid, "class_name": cls, "n": len(d), "succ": int(win.sum()), "top1": bool(win[0])})
    return pd.DataFrame(out)


def summarise(a: pd.DataFrame, b: pd.DataFrame, names=("A", "B"), seed: int = 0, n_boot: int = 2000) -> pd.DataFrame:
    """Per class (and Total): each arm's success / all and top-1 (%), the paired per-scene differences (B - A) with
    bootstrap 95 % intervals, top-1 b/c and its exact McNemar p (scenes both arms generated on)."""
    rng = np.random.default_rng(seed)
    ps = per_scene(a).merge(per_scene(b), on=["scene_id", "class_name"], suffixes=("_a", "_b"))
    out = []
    for cls, d in [*ps.groupby("class_name"), ("Total", ps)]:
        rec = {"class": cls, "scenes": len(d)}
        for s, name in zip("ab", names):
            rec[f"{name} succ/all %"] = 100 * d[f"succ_{s}"].sum() / max(d[f"n_{s}"].sum(), 1)
            rec[f"{name} top-1 %"] = 100 * d[f"top1_{s}"].mean()
        diff = (d["succ_b"] / d["n_b"].clip(lower=1) - d["succ_a"] / d["n_a"].clip(lower=1)).to_numpy()
        t1 = d["top1_b"].astype(float).to_numpy() - d["top1_a"].astype(float).to_numpy()
        idx = rng.integers(0, len(d), (n_boot, len(d)))
        for key, v in (("d succ/all", diff), ("d top-1", t1)):
            lo, hi = np.percentile(v[idx].mean(axis=1), [2.5, 97.5])
            rec[key] = f"{100 * v.mean():+.1f} ({100 * lo:+.1f}, {100 * hi:+.1f})"
        bw, aw = int((t1 > 0).sum()), int((t1 < 0).sum())
        rec["top-1 b/c"] = f"{bw}/{aw}"
        rec["McNemar p"] = MC.test(np.array([[0, bw], [aw, 0]]))["p_exact"]
        out.append(rec)
    return pd.DataFrame(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--run", default="/work/final2")
    ap.add_argument("--models", help="the arm's GM models folder")
    ap.add_argument("--arm", default="A")
    ap.add_argument("--scenes", type=int, default=80)
    ap.add_argument("--select", type=int, default=20, help="candidates selected (5.2.5 two-stage) and executed")
    ap.add_argument("--out", default="/tmp/ab_demos")
    ap.add_argument("--shard", type=int, default=None, help="the run's generation procedure on this test shard")
    ap.add_argument("--rest", action="store_true", help="--shard: also execute the candidates after --select")
    ap.add_argument("--summarise", nargs=2, metavar=("A", "B"), help="arms (folders under --out; run: the run's own)")
    args = ap.parse_args()
    if args.summarise:

        def load(arm):
            if arm == "run":
                return run_rows(args.run)
            return pd.concat([pd.read_parquet(p) for p in sorted((Path(args.out) / arm).glob("rows*.parquet"))])

        a, b = (load(arm) for arm in args.summarise)
        both = sorted(set(a.scene_id) & set(b.scene_id))
        a, b = a[a.scene_id.isin(both)], b[b.scene_id.isin(both)]
        for label, (ta, tb) in (
            (f"top {args.select}", (top_ranked(a, args.select), top_ranked(b, args.select))),
            ("all executed", (a, b)),
        ):
            if label == "all executed" and b.groupby("scene_id").size().min() <= args.select:
                continue
            print(f"\n### {label} per scene\n")
            print(summarise(ta, tb, names=args.summarise).round(3).to_markdown(index=False))
            by_type = {arm: 100 * t.groupby("grasp_type").apply(lambda g: (g.success & g.counted).mean())
                       for arm, t in zip(args.summarise, (ta, tb))}  # fmt: skip
            counts = {f"{arm} n": t.grasp_type.value_counts() for arm, t in zip(args.summarise, (ta, tb))}
            print("\nsuccess % by grasp type\n")
            print(pd.DataFrame({**by_type, **counts}).round(1).to_markdown())
        for arm, r in zip(args.summarise, (a, b)):
            print(
                f"{arm}: {r['scene_id'].nunique()} scenes, {len(r)} rollouts, types {r['grasp_type'].value_counts().to_dict()}"
            )
        return
    if args.shard is not None:
        run_shard(args)
        return
    run(args)


if __name__ == "__main__":
    main()
