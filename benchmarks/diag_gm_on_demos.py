"""GM on its own demonstrations: does a grasp type that the demonstrator executes reliably survive learning,
transfer and generation on the very object and pose it was demonstrated on? (thesis 5.2.5; docs/generative.md,
"What GM reaches, and where it fails").

For every found demonstration of a finished run and each of its 7 views (`results/grasping/demo_views.parquet`, the
clouds its 70 models were learned from), GM generates on that view's cloud with all of the run's models and its
`grasping.gm` settings (seed `rng_for(seed, "diag_gm_on_demos", type, view)`); the `--per-type` best-ranked
candidates of the demonstrated type, and the `--per-type` best-ranked of any type, are executed by the real
executor in the demonstration's own settled scene.  A type whose own grasps fail on its own object loses what makes
the demonstration work somewhere between the recording and the executed candidate (its contact models, the
configuration model, the closing targets), not in the transfer to a new shape.  Per type: the demonstration's own
re-execution under pose noise (`demo_check`, when the run has it), own-type GM success, and the success of the best
grasps of any type, with the types those were.

    .venv/bin/python benchmarks/diag_gm_on_demos.py --run RUN [--per-type 5] [--threads 2] [--types rim spherical]
        [--gm KEY:VALUE ...]  (the run's `grasping.gm` with these keys changed, e.g. squeeze_joints:closing)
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

from benchmarks.runs import parse_settings, run_config, run_models  # noqa: E402
from pipeline.core.formats import read_parquet  # noqa: E402
from pipeline.core.seeds import rng_for  # noqa: E402
from pipeline.grasping.generative import generation as GN  # noqa: E402
from pipeline.grasping.generative import model as G  # noqa: E402
from pipeline.grasping.generative import stages as gm_stages  # noqa: E402
from pipeline.grasping.generative.demonstration import scene_of  # noqa: E402
from pipeline.sim import stages as SS  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--run", required=True)
    ap.add_argument("--per-type", type=int, default=5)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--types", nargs="*", default=None, help="only these grasp types (default: all)")
    ap.add_argument("--gm", nargs="*", default=[], help="KEY:VALUE changes to the run's grasping.gm")
    args = ap.parse_args()
    run_dir = Path(args.run)
    cfg = run_config(run_dir)
    res = run_dir / "results" / "grasping"
    demos = read_parquet(res / "demos.parquet")
    views = read_parquet(res / "demo_views.parquet")
    params = G.GMParams.from_config({**cfg["grasping"]["gm"], **parse_settings(args.gm)})
    models = run_models(run_dir, params)
    sim = {**cfg["sim"], "threads": args.threads, "mcap": {**cfg["sim"]["mcap"], "grasps_per_shard": 0}}
    check = res / "demo_check" / "demo_check.parquet"
    noisy = read_parquet(check).set_index("grasp_type") if check.exists() else None
    rows = []
    for _, demo in demos[demos["found"].astype(bool)].sort_values("grasp_type_index").iterrows():
        gtype = str(demo["grasp_type"])
        if args.types and gtype not in args.types:
            continue
        scene = pd.DataFrame([scene_of(demo.to_dict())])
        for _, v in views[views["grasp_type"] == gtype].sort_values("view").iterrows():
            _, cloud = gm_stages.view_cloud(v, params.feature_radius)
            if cloud is None:
                continue
            g = GN.generate(models, cloud, rng_for(int(cfg["seed"]), "diag_gm_on_demos", gtype, int(v["view"])), params)
            table = GN.candidates_table(str(demo["scene_id"]), g)
            ok = GN.selectable(g.below_table, g.path_clearance, params)
            table = table[ok].sort_values("rank")
            own = table[table["grasp_type"] == gtype].head(args.per_type).assign(arm="own type")
            best = table.head(args.per_type).assign(arm="any type")
            cands = pd.concat([own, best]).drop_duplicates("rank")
            cands["candidate_id"] = cands["rank"].to_numpy(np.int32)
            out = SS.run_rollouts(scene, cands, sim, Path("/tmp") / "diag_gm_on_demos.mcap", root=run_dir)
            out = out.merge(cands[["candidate_id", "rank"]], on="candidate_id")
            out["win"] = out["success"] & out["counted"]
            for arm, sel in (("own type", own), ("any type", best)):
                o = out[out["rank"].isin(sel["rank"])].merge(sel[["rank"]], on="rank")
                rows.append({"type": gtype, "object": demo["object_id"], "view": int(v["view"]), "arm": arm,
                             "executed": len(o), "counted": int(o["counted"].sum()), "success": int(o["win"].sum()),
                             "types": ",".join(sorted(set(sel["grasp_type"])))})  # fmt: skip
            print(f"{gtype} view {int(v['view'])}: own {rows[-2]['success']}/{rows[-2]['executed']}, "
                  f"any {rows[-1]['success']}/{rows[-1]['executed']} ({rows[-1]['types']})", flush=True)  # fmt: skip
    r = pd.DataFrame(rows)
    table = []
    for (gtype, obj), d in r.groupby(["type", "object"], sort=False):
        rec = {"type": gtype, "object": obj}
        if noisy is not None and gtype in noisy.index:
            rec["demonstration under noise"] = f"{int(noisy.loc[gtype, 'successes'])}/{int(noisy.loc[gtype, 'trials'])}"
        for arm in ("own type", "any type"):
            a = d[d["arm"] == arm]
            rec[f"GM {arm}"] = f"{a['success'].sum()}/{a['counted'].sum()} counted of {a['executed'].sum()}"
        table.append(rec)
    print(pd.DataFrame(table).to_markdown(index=False))


if __name__ == "__main__":
    main()
