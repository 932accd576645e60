"""Benchmark: CHOP vocabulary learning (Algorithm 1) end to end, layer-1 extraction included.

    .venv/bin/python benchmarks/bench_chop_learning.py            # both cases
    .venv/bin/python benchmarks/bench_chop_learning.py --case mnist1k

Cases: `mnist1k`, 1,000 MNIST training digits (28 x 28); `mnist_rot12k`, the 12,000-image MNIST-rotation
training set of Section 3.5.1. Goals on the 2-core machine: under 1 and under 5 minutes. Each case runs in its own
process so the peak resident memory (resource.getrusage) is its own. Prints time per layer and peak memory.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

CASES = {"mnist1k": ("mnist", 1000, 60.0), "mnist_rot12k": ("mnist_rot", 12000, 300.0)}


def run_case(name: str) -> dict:
    import numpy as np

    from pipeline.chop import features, layers
    from pipeline.shapes import datasets as shapes

    kind, n, goal = CASES[name]
    rng = np.random.default_rng(0)
    data = shapes.build(kind, ROOT / "resources", n, 1, rng, 28)
    train = data.images[(data.table["split"] == "train").to_numpy()]
    t0 = time.perf_counter()
    l1 = features.extract(train)
    t1 = time.perf_counter()
    learned, parts, modes, status = layers.learn(l1, layers.Params(seed=1))
    t2 = time.perf_counter()
    return {
        "case": name,
        "images": int(len(train)),
        "goal_s": goal,
        "extract_s": t1 - t0,
        "learn_s": t2 - t1,
        "total_s": t2 - t0,
        "layers": len(learned),
        "per_layer": [
            {
                "layer": s["layer"],
                "realisations": s["n_realisations"],
                "edges": s["n_edges"],
                "parts_next": s.get("n_parts", 0),
                "seconds": sum(s.get("seconds", {}).values()),
            }
            for s in status
        ],
        "parts": parts.groupby("layer").size().tolist(),
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", choices=list(CASES))
    ap.add_argument("--json", action="store_true", help="print one JSON line (used internally)")
    args = ap.parse_args()
    if args.case and args.json:
        print(json.dumps(run_case(args.case)))
        return
    for name in [args.case] if args.case else list(CASES):
        out = subprocess.run(
            [sys.executable, __file__, "--case", name, "--json"], capture_output=True, text=True, check=True
        )
        r = json.loads(out.stdout.strip().splitlines()[-1])
        ok = "OK" if r["total_s"] < r["goal_s"] else "OVER GOAL"
        print(
            f"{name}: {r['images']} images, {r['layers']} layers, parts per layer {r['parts']}; "
            f"total {r['total_s']:.1f} s (extraction {r['extract_s']:.1f} s), goal {r['goal_s']:.0f} s: {ok}; "
            f"peak memory {r['peak_rss_mb']:.0f} MB"
        )
        for pl in r["per_layer"]:
            print(
                f"  layer {pl['layer']:2d} -> {pl['layer'] + 1}: {pl['realisations']:7d} realisations, "
                f"{pl['edges']:8d} edges, {pl['parts_next']:3d} parts found, {pl['seconds']:6.2f} s"
            )


if __name__ == "__main__":
    main()
