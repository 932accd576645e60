"""Paired A/B of the HOG baseline's linear SVM (`chop_eval.classify.hog_solver`): LinearSVC (`liblinear`) against
SGDClassifier with the hinge loss (`sgd`), on the same seeded splits, accuracy and time.

The dataset is rebuilt as prepare_shapes builds it (its stage rng) at the sizes asked for, the splits are the
classify stage's (its stage seed, `chop_eval.classify` of the config given), and `classification.compare` runs
`hog_svm` alone once per solver; one markdown row per (solver, repeat) and a mean row.

    nice -n 19 python benchmarks/ab_hog_solver.py --dataset mnist_rot [--train 1200 --test 2000]
        [--configfile profiles/mnist_rot_thesis.yaml] [--solvers liblinear sgd]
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
import yaml

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from pipeline.config import validate_config  # noqa: E402
from pipeline.core.seeds import derive_seed, rng_for  # noqa: E402
from pipeline.experiments import classification as cl  # noqa: E402
from pipeline.shapes import datasets as shapes  # noqa: E402


def merge(base: dict, over: dict) -> dict:
    out = copy.deepcopy(base)
    for k, v in over.items():
        out[k] = merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dataset", default="mnist_rot")
    ap.add_argument("--configfile", default=None, help="an overlay on config.yaml (a profile)")
    ap.add_argument("--train", type=int, default=None)
    ap.add_argument("--test", type=int, default=None)
    ap.add_argument("--solvers", nargs="+", default=list(cl.HOG_SOLVERS))
    args = ap.parse_args()
    config = yaml.safe_load((ROOT / "config.yaml").read_text())
    if args.configfile:
        config = merge(config, yaml.safe_load(Path(args.configfile).read_text()))
    config = validate_config(config)
    sizes = config["shapes"]["sizes"][args.dataset]
    n_train, n_test = args.train or sizes["train"], args.test or sizes["test"]
    seed = int(config["seed"])
    data = shapes.build(args.dataset, ROOT / "resources", n_train, n_test, rng_for(seed, "prepare_shapes", args.dataset),
                        int(config["shapes"]["image_size"]))  # fmt: skip
    meta, images = data.table, data.images
    inputs = cl.Inputs(images, meta.label.to_numpy(), meta.split.to_numpy())
    params = dict(config["chop_eval"]["classify"], methods=["hog_svm"])
    stage_seed = derive_seed(seed, "classify", args.dataset)
    print(f"| {args.dataset} {n_train} / {n_test} | repeat | accuracy % | fit s | setting |")
    print("| --- | --- | --- | --- | --- |")
    for solver in args.solvers:
        t0 = time.perf_counter()
        res = cl.compare(args.dataset, inputs, {**params, "hog_solver": solver}, stage_seed)
        wall = time.perf_counter() - t0
        for _, r in res.iterrows():
            print(f"| {solver} | {r['repeat']} | {100 * r.accuracy:.2f} | {r.fit_s:.1f} | {r.setting} |", flush=True)
        print(f"| {solver} | mean | {100 * res.accuracy.mean():.2f} ± {100 * np.std(res.accuracy, ddof=1) if len(res) > 1 else 0:.2f}"
              f" | {wall:.1f} (wall, HOG features included) | |", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
