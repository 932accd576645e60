"""A/B: why OR grouping lowers top-5 in the Section 3.4.4 ablation (object silhouettes, the or_ablation stage's picks).

The `or_ablation` stage's images and seeds (from a finished `results/shapes/objects/images.parquet`); per vocabulary
(grouping off, on at several `or_threshold`s): parts and labels per layer, the top layer the test images reach, and
top-1 / top-5 under the scoring variants of `pipeline.experiments.or_ablation.top_node_scores`: node = part (the
stage's) or OR label, layers = the top layer (the stage's) or every layer above 1. Prints one JSON line per
(vocabulary, scoring) and writes them to --json.

    nice -n 15 .venv/bin/python benchmarks/ab_or_top5.py --thresholds 0.15 0.3 --json out.jsonl
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--images", default=str(ROOT / "results" / "shapes" / "objects" / "images.parquet"))
    ap.add_argument("--thresholds", nargs="+", type=float, default=[0.15])
    ap.add_argument("--json", default=None)
    ap.add_argument("--bootstrap", type=int, default=2000, help="resamples of the test objects (paired, on - off)")
    args = ap.parse_args()

    import yaml

    from pipeline.chop import features, inference, vocabulary
    from pipeline.chop.layers import Params
    from pipeline.config import validate_config
    from pipeline.core.seeds import derive_seed, rng_for
    from pipeline.experiments import or_ablation as ORA
    from pipeline.shapes.datasets import load_images

    config = validate_config(yaml.safe_load((ROOT / "config.yaml").read_text()))
    seed = int(config["seed"])
    a = config["chop_eval"]["or_ablation"]
    meta, images = load_images(args.images)
    picks = ORA.pick_images(meta, a["train_images"], a["test_images"], rng_for(seed, "or_ablation"))
    chop = {k: v for k, v in config["chop"].items() if k != "datasets"}
    base = Params.from_dict({**chop, "seed": derive_seed(seed, "or_ablation") % 2**31})
    labels = meta.label.to_numpy()
    n_classes = int(labels.max()) + 1
    y_test = labels[picks["test"]]
    train_labels = dict(zip(picks["train"], labels[picks["train"]]))
    print(f"{len(picks['train'])} train, {len(picks['test'])} test images; test classes {len(set(y_test))}; "
          f"test objects per class: {meta.iloc[picks['test']].groupby('label').size().describe().to_dict()}",
          file=sys.stderr)  # fmt: skip
    vocabs = [("off", dataclasses.replace(base, or_grouping=False))] + [
        (f"on@{t}", dataclasses.replace(base, or_grouping=True, or_threshold=t)) for t in args.thresholds
    ]
    hits = {}  # (vocabulary, node, layers, k) -> per-test-image hit
    for name, params in vocabs:
        t0 = time.perf_counter()
        parts, vocab, _ = vocabulary.learn_vocabulary(images[picks["train"]], params)
        real = {s: inference.infer(features.extract_with(images[i], i, params), vocab) for s, i in picks.items()}
        top = real["test"].groupby("image").layer.max()
        reach = top.reindex(picks["test"], fill_value=1).value_counts().sort_index()
        per_layer = parts.groupby("layer").agg(parts=("part", "size"), labels=("label", "nunique"))
        for node in ("part", "label"):
            for which in ("top", "all"):
                s = ORA.top_node_scores(real["train"], train_labels, real["test"], picks["test"], n_classes,
                                        node=node, layers=which)  # fmt: skip
                srt = np.sort(s, axis=1)
                for k in (1, 5):
                    order = np.argsort(-s, axis=1, kind="stable")[:, :k]
                    hits[(name, node, which, k)] = (order == y_test[:, None]).any(axis=1)
                row = {
                    "vocabulary": name,
                    "node": node,
                    "layers": which,
                    "top1": ORA.top_k_accuracy(s, y_test, 1),
                    "top5": ORA.top_k_accuracy(s, y_test, 5),
                    "tied_5th": float(np.mean(np.isclose(srt[:, -5], srt[:, -6], rtol=0, atol=1e-5))),
                    "parts": per_layer.parts.tolist(),
                    "labels": per_layer.labels.tolist(),
                    "top_layer_reached": {int(k): int(v) for k, v in reach.items()},
                    "seconds": time.perf_counter() - t0,
                }
                print(json.dumps(row), flush=True)
                if args.json:
                    with open(args.json, "a") as f:
                        f.write(json.dumps(row) + "\n")
    # paired cluster bootstrap over the test objects: the views of one object are not independent draws
    obj = meta.object_id.to_numpy()[picks["test"]]
    names, inv = np.unique(obj, return_inverse=True)
    rng = np.random.default_rng(0)
    draws = rng.integers(len(names), size=(args.bootstrap, len(names)))
    weight = np.stack([np.bincount(d, minlength=len(names)) for d in draws])[:, inv]  # (B, test images)
    for (name, node, which, k), h in hits.items():
        if name == "off":
            continue
        d = h.astype(float) - hits[("off", node, which, k)]
        boot = (weight * d).sum(1) / weight.sum(1)
        per_obj = np.bincount(inv, weights=h) / np.bincount(inv)
        row = {"vocabulary": name, "node": node, "layers": which, "k": k, "on_minus_off": float(d.mean()),
               "ci95": np.percentile(boot, [2.5, 97.5]).round(4).tolist(), "test_objects": len(names),
               "objects_mostly_hit_on": int((per_obj > 0.5).sum()),
               "objects_mostly_hit_off": int((np.bincount(inv, weights=hits[("off", node, which, k)])
                                              / np.bincount(inv) > 0.5).sum())}  # fmt: skip
        print(json.dumps(row), flush=True)
        if args.json:
            with open(args.json, "a") as f:
                f.write(json.dumps(row) + "\n")


if __name__ == "__main__":
    main()
