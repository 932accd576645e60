"""Benchmark: per-part Procrustes soft counts, a wider C grid and an 8 x 8 pyramid level against HOG.

On one dataset's default-profile results (the learned vocabulary and inference of a finished run), on the DAG's
own seeded splits (the seed is read from that run's `classification.parquet`, so the splits are the `classify`
stage's), each change alone and together, every setting chosen by 3-fold cross-validation inside each training
split: the descriptor before these changes (pyramid 1, 2, 4, 7 only); + soft counts (the frame sets of `chop_eval.classify.pyramid` plus raw + rotation
with each shape kind and with all four); + a wider C grid (also given to HOG, the grid is shared); + the pyramid
levels 1, 2, 4, 7, 8 as a second grid candidate (today's default). Prints one markdown table, accuracy % mean +- std.

    .venv/bin/python benchmarks/bench_chop_shape_soft.py --results /work/fullrun/results --dataset mnist_rbi
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse
import copy
import json
import sys
import time
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

WIDE_C = [0.001, 0.003, 0.01, 0.03, 0.1, 1.0]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--results", default=str(ROOT / "results"))
    ap.add_argument("--dataset", default="mnist_rbi")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--variants", nargs="+", default=None, help="subset of the variant names (default: all)")
    ap.add_argument("--hog", action=argparse.BooleanOptionalAction, default=True)
    args = ap.parse_args()

    import pyarrow.parquet as pq
    import yaml

    from pipeline.config import validate_config
    from pipeline.core.formats import read_parquet
    from pipeline.experiments import classification as cl
    from pipeline.experiments import descriptor as DESC
    from pipeline.shapes.datasets import load_images

    config = validate_config(yaml.safe_load((ROOT / "config.yaml").read_text()))
    base = {**copy.deepcopy(config["chop_eval"]["classify"]), "repeats": args.repeats}
    pyr = {**base["pyramid"], "grids": [[1, 2, 4, 7]]}  # the pyramid before the 8 x 8 candidate
    base["pyramid"] = pyr
    res_dir, ds = Path(args.results), args.dataset
    d = res_dir / "chop" / ds
    seed = int(pq.read_schema(d / "classification.parquet").metadata[b"pipeline.seed"])
    meta, images = load_images(res_dir / "shapes" / ds / "images.parquet")
    real, parts = read_parquet(d / "inference.parquet"), read_parquet(d / "vocabulary" / "parts.parquet")
    ppl = parts.groupby("layer").size().to_dict()
    ids, labels, split = meta.id.to_numpy(), meta.label.to_numpy(), meta.split.to_numpy()

    t0 = time.perf_counter()
    model = DESC.fit_shape_model(real[real.image.isin(ids[split == "train"])])  # training images only
    frames = list(DESC.FRAMES) + list(DESC.SHAPE_KINDS)
    blocks = DESC.pyramid_blocks(real, ids, ppl, images.shape[1:], frames, (1, 2, 4, 7, 8), pyr["rotation_layers"],
                              pyr["box"], model)  # fmt: skip
    print(f"shape model + blocks: {time.perf_counter() - t0:.1f} s", file=sys.stderr)

    soft_sets = [["raw", "rotation", k] for k in DESC.SHAPE_KINDS] + [["raw", "rotation", *DESC.SHAPE_KINDS]]
    soft = {**pyr, "frame_sets": pyr["frame_sets"] + soft_sets}
    grid8 = {"grids": [[1, 2, 4, 7], [1, 2, 4, 7, 8]]}  # today's default
    variants = {
        "before": (base, base),
        "soft counts": ({**base, "pyramid": soft}, None),
        "wide C": ({**base, "C": WIDE_C}, {**base, "C": WIDE_C}),
        "8x8 level": ({**base, "pyramid": {**pyr, **grid8}}, None),
        "soft + wide C": ({**base, "C": WIDE_C, "pyramid": soft}, None),
        "8x8 + wide C": ({**base, "C": WIDE_C, "pyramid": {**pyr, **grid8}}, None),
        "all together": ({**base, "C": WIDE_C, "pyramid": {**soft, **grid8}}, None),
    }
    rows = []
    for name, (p_chop, p_hog) in variants.items():
        if args.variants and name not in args.variants:
            continue
        for method, p, inputs in (
            ("chop", p_chop, cl.Inputs(images, labels, split, chop_blocks=blocks)),
            ("hog_svm", p_hog, cl.Inputs(images, labels, split)),
        ):
            if p is None or (method == "hog_svm" and not args.hog):
                continue
            t0 = time.perf_counter()
            res = cl.compare(ds, inputs, {**p, "methods": [method]}, seed)
            chosen = [json.loads(s) for s in res.setting]
            rows.append((name, method, 100 * res.accuracy.mean(), 100 * res.accuracy.std(ddof=1), json.dumps(chosen)))
            print(f"{rows[-1][:4]} {time.perf_counter() - t0:.0f} s; {res.accuracy.round(4).tolist()}", file=sys.stderr)
            print(f"  chosen: {[(s.get('frames'), s.get('grid'), s.get('cell_size'), s['C']) for s in chosen]}",
                  file=sys.stderr)  # fmt: skip
    t = pd.DataFrame(rows, columns=["variant", "method", "mean", "std", "settings"])
    t["accuracy %"] = [f"{m:.1f} ± {s:.1f}" for m, s in zip(t["mean"], t["std"])]
    print(f"{ds}: accuracy % over {args.repeats} seeded splits (the classify stage's; same for every row)\n")
    print(t[["variant", "method", "accuracy %"]].to_markdown(index=False))


if __name__ == "__main__":
    main()
