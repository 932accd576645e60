"""Benchmark: the ablation of CHOP's classification descriptor (Section 3.5) against HOG on the same splits.

Each change alone and together, on the seeded splits of `chop_eval.classify` (the same for every row):
the old descriptor (Eq. 3.6 eigenvalues + a 1, 2 bag of parts, standardised), the per-(layer, cell) pyramid in the
raw frame, the pyramid with the frames chosen by cross-validation (raw, translation, scale, rotation), each with
the non-maxima suppression radius of each results folder given (e.g. the default 2 and a copy learned with 1),
and HOG + linear SVM with its cell size and C cross-validated. Prints one markdown table, accuracy % mean +- std.

    .venv/bin/python benchmarks/bench_chop_descriptor.py --results r2=results r1=/elsewhere/results \\
        --datasets animals mnist_rot --repeats 2
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse
import copy
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--results", nargs="+", default=[f"nms2={ROOT / 'results'}"], help="name=folder ...")
    ap.add_argument("--datasets", nargs="+", default=["animals", "mnist_rot", "mnist_rbi", "convex"])
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--hog", action=argparse.BooleanOptionalAction, default=True)
    ap.add_argument("--old", action=argparse.BooleanOptionalAction, default=True)
    args = ap.parse_args()

    import yaml

    from pipeline.config import validate_config
    from pipeline.core.formats import read_parquet
    from pipeline.experiments import classification as cl
    from pipeline.experiments import descriptor, retrieval
    from pipeline.shapes.datasets import load_images

    config = validate_config(yaml.safe_load((ROOT / "config.yaml").read_text()))
    base = copy.deepcopy(config["chop_eval"]["classify"])
    base["repeats"] = args.repeats
    pyr = base["pyramid"]
    raw_only = {**pyr, "frame_sets": [["raw"]]}
    rows = []
    for ds in args.datasets:
        first = dict(x.split("=", 1) for x in args.results)
        meta, images = load_images(Path(next(iter(first.values()))) / "shapes" / ds / "images.parquet")
        ids = meta.id.to_numpy()
        seed = 20190101
        for name, folder in first.items():
            d = Path(folder) / "chop" / ds
            real, parts = read_parquet(d / "inference.parquet"), read_parquet(d / "vocabulary" / "parts.parquet")
            ppl = parts.groupby("layer").size().to_dict()
            variants = []
            if args.old:
                edges = read_parquet(d / "inference_edges.parquet")
                old = np.concatenate(
                    [
                        retrieval.image_descriptors(real, edges, ids, sorted(ppl), 16),
                        descriptor.bag_of_parts(real, ids, ppl, (1, 2), images.shape[1:]),
                    ],
                    axis=1,
                )
                variants.append(
                    ("old descriptor", cl.Inputs(images, meta.label.to_numpy(), meta.split.to_numpy(), old), base)
                )
            t0 = time.perf_counter()
            blocks = descriptor.pyramid_blocks(
                real,
                ids,
                ppl,
                images.shape[1:],
                descriptor.FRAMES,
                sorted({g for gs in pyr["grids"] for g in gs}),
                pyr["rotation_layers"],
                pyr["box"],
            )
            print(f"{ds} {name}: blocks in {time.perf_counter() - t0:.2f} s", file=sys.stderr)
            data = cl.Inputs(images, meta.label.to_numpy(), meta.split.to_numpy(), chop_blocks=blocks)
            variants.append(("pyramid, raw frame", data, {**base, "pyramid": raw_only}))
            variants.append(("pyramid, frames by CV", data, base))
            for label, inputs, p in variants:
                res = cl.compare(ds, inputs, {**p, "methods": ["chop"]}, seed)
                rows.append(
                    (ds, f"{label} ({name})", res.accuracy.mean(), res.accuracy.std(ddof=1), res.setting.iloc[-1])
                )
                print(rows[-1], file=sys.stderr)
        if args.hog:
            res = cl.compare(
                ds,
                cl.Inputs(images, meta.label.to_numpy(), meta.split.to_numpy()),
                {**base, "methods": ["hog_svm"]},
                seed,
            )
            rows.append(
                (ds, "HOG + SVM (cell, C by CV)", res.accuracy.mean(), res.accuracy.std(ddof=1), res.setting.iloc[-1])
            )
            print(rows[-1], file=sys.stderr)
    t = pd.DataFrame(rows, columns=["dataset", "variant", "mean", "std", "last setting"])
    t["cell"] = [f"{100 * m:.1f} ± {100 * s:.1f}" for m, s in zip(t["mean"], t["std"])]
    wide = t.pivot(index="variant", columns="dataset", values="cell").reindex(columns=args.datasets)
    print(f"accuracy % over {args.repeats} seeded splits (same for every row)\n")
    print(wide.to_markdown())
    print()
    print(t[["dataset", "variant", "last setting"]].to_markdown(index=False))


if __name__ == "__main__":
    main()
