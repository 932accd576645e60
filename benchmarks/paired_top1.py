"""The networks' top-ranked grasp against GM's on the same test scenes of a finished run, per training seed (thesis
Section 5.5: the top grasp of GM against that of GEA1 / GEA2; the evaluation's tables give each method's rate,
this gives the paired difference).

Per scene, GM's top grasp is its best-ranked kept (counted) test grasp and a network's is the kept grasp it gives
the highest p_success (`results/grasping/predictions/{em1,em2,eml}/test.parquet` for seed 0,
`predictions/seeds/{seed}/...` for the others); the difference of their outcomes, with a 95 % bootstrap interval
over scenes (2,000 resamples, seed 0) and the discordant pairs (b: the network's top grasp succeeds and GM's
fails; c: the reverse).

    .venv/bin/python benchmarks/paired_top1.py --run RUN [--seeds 0 1 2]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from benchmarks.runs import read_stage  # noqa: E402

NETWORKS = {"em1": "GEA1 (EM1)", "em2": "GEA2 (EM2)", "eml": "GEA-L (EM-L)"}


def top(df: pd.DataFrame, col: str, ascending: bool) -> pd.Series:
    return (
        df.sort_values(col, ascending=ascending, kind="stable")
        .groupby("scene_id")
        .head(1)
        .set_index("scene_id")["success"]
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--run", required=True)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    args = ap.parse_args()
    res = Path(args.run) / "results" / "grasping"
    cands = read_stage(args.run, "candidates")[["scene_id", "candidate_id", "rank"]]
    rolls = read_stage(args.run, "rollouts")[["scene_id", "candidate_id", "success", "counted"]]
    kept = cands.merge(rolls, on=["scene_id", "candidate_id"])
    rng = np.random.default_rng(0)
    print("| seed | " + " | ".join(NETWORKS.values()) + " |\n| --- |" + " --- |" * len(NETWORKS))
    for seed in args.seeds:
        cells = []
        for net in NETWORKS:
            sub = Path(net) if seed == 0 else Path("seeds") / str(seed) / net
            pred = pd.read_parquet(res / "predictions" / sub / "test.parquet")
            d = kept.merge(pred, on=["scene_id", "candidate_id"])  # the kept grasps the networks scored
            gm, nn = top(d, "rank", True).align(top(d, "p_success", False), join="inner")
            diff = nn.astype(float).to_numpy() - gm.astype(float).to_numpy()
            lo, hi = np.percentile(diff[rng.integers(0, len(diff), (2000, len(diff)))].mean(axis=1), [2.5, 97.5])
            cells.append(f"{100 * nn.mean():.1f} %, {100 * diff.mean():+.1f} ({100 * lo:+.1f}, {100 * hi:+.1f}), "
                         f"b {int((diff > 0).sum())}, c {int((diff < 0).sum())}")  # fmt: skip
        print(f"| {seed} | " + " | ".join(cells) + " |")
    print(f"\nGM {100 * gm.mean():.1f} % ({int(gm.sum())}/{len(gm)} scenes)")


if __name__ == "__main__":
    main()
