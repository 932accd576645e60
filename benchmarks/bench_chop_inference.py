"""Benchmark: mean CHOP inference time per 28x28 test image (Algorithm 2, Section 3.2.2), on one core.

The thesis reports 0.5-3 s per image (Matlab, Section 3.4.1); the goal here is <= 10 ms. The vocabulary is the
default profile's (`results/chop/{dataset}/vocabulary/`) when it exists, otherwise one learned here, in memory,
from the dataset's training images with the default parameters (`layers.Params()`, Section 3.4). Two figures:

- batched: every test image through `infer` in one call (what the `infer` stage does), time / image count;
- one at a time: each image alone (layer-1 extraction + infer), the latency a single query sees.

    .venv/bin/python benchmarks/bench_chop_inference.py [--dataset animals] [--images 500] [--repeats 3]
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"  # one core, before numpy loads

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dataset", default="animals")
    ap.add_argument("--images", type=int, default=500, help="test images timed")
    ap.add_argument("--single", type=int, default=100, help="of those, images timed one at a time")
    ap.add_argument("--repeats", type=int, default=3, help="batched runs (the best is reported)")
    ap.add_argument("--results", default=str(ROOT / "results"))
    args = ap.parse_args()

    import cv2

    cv2.setNumThreads(1)
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})

    from pipeline.chop import features, inference, layers, vocabulary
    from pipeline.shapes.datasets import load_images

    table = Path(args.results) / "shapes" / args.dataset / "images.parquet"
    if not table.exists():
        sys.exit(f"{table} is missing: run `snakemake --cores 2 {table.relative_to(ROOT)}` first")
    meta, images = load_images(table)
    folder = Path(args.results) / "chop" / args.dataset / "vocabulary"
    if (folder / "parts.parquet").exists():
        vocab, source = vocabulary.load_vocabulary(folder), str(folder)
    else:
        train = np.flatnonzero(meta.split == "train")
        t0 = time.perf_counter()
        _, vocab, _ = vocabulary.learn_vocabulary(images[train], layers.Params())
        source = f"learned here from {len(train)} training images in {time.perf_counter() - t0:.1f} s"
    test = np.flatnonzero(meta.split == "test")[: args.images]
    imgs, ids = images[test], meta.id.to_numpy()[test]
    assert imgs.shape[1:] == (28, 28), imgs.shape

    best = np.inf
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        l1 = features.extract_with(imgs, ids, vocab.params)
        real = inference.infer(l1, vocab)
        best = min(best, time.perf_counter() - t0)
    single = inference.timed(imgs[: args.single], ids[: args.single], ["test"] * min(args.single, len(ids)), vocab)
    # the Section 3.5 descriptor of each image alone, after its inference: every frame and pyramid level the
    # default config's settings use (what the classify stage builds), and again with the four shape kinds added
    # (their mean shapes fitted, for timing only, on the batched realisations above)
    import yaml

    from pipeline.config import validate_config
    from pipeline.experiments import descriptor

    pyr = validate_config(yaml.safe_load((ROOT / "config.yaml").read_text()))["chop_eval"]["classify"]["pyramid"]
    grid = sorted({g for gs in pyr["grids"] for g in gs})
    frames = list(descriptor.FRAMES)
    with_kinds = frames + list(descriptor.SHAPE_KINDS)
    model = descriptor.fit_shape_model(real)
    ppl = vocab.parts.groupby("layer").size().to_dict()
    desc_ms, kinds_ms = [], []
    for img, i in zip(imgs[: args.single], ids[: args.single]):
        r1 = inference.infer(features.extract_with(img[None], [i], vocab.params), vocab, image_ids=[int(i)])
        for fr, out in ((frames, desc_ms), (with_kinds, kinds_ms)):
            t0 = time.perf_counter()
            b = descriptor.pyramid_blocks(r1, [int(i)], ppl, (28, 28), fr, grid, pyr["rotation_layers"], pyr["box"],
                                          model)  # fmt: skip
            b.assemble(fr, grid)
            out.append(1e3 * (time.perf_counter() - t0))
    kinds_ms = np.asarray(kinds_ms)
    desc_ms = np.asarray(desc_ms)

    print(
        f"dataset {args.dataset}: {len(ids)} test images 28x28, vocabulary {vocab.n_layers} layers, "
        f"{len(vocab.parts)} parts ({source}); 1 core"
    )
    print(f"realisations per layer: {real.groupby('layer').size().to_dict()}")
    print(f"batched inference: {1e3 * best / len(ids):.3f} ms per image (best of {args.repeats}; goal <= 10 ms)")
    print(
        f"one image at a time: mean {single.total_ms.mean():.2f} ms, median {single.total_ms.median():.2f} ms "
        f"(layer-1 extraction {single.extract_ms.mean():.2f} ms) over {len(single)} images"
    )
    both = single.total_ms.to_numpy() + desc_ms
    print(
        f"descriptor (4 frames, pyramid {grid}) one image at a time: mean {desc_ms.mean():.2f} ms, median "
        f"{np.median(desc_ms):.2f} ms; inference + descriptor: mean {both.mean():.2f} ms, median {np.median(both):.2f} ms"
    )
    both = single.total_ms.to_numpy() + kinds_ms
    print(
        f"descriptor + 4 shape kinds one image at a time: mean {kinds_ms.mean():.2f} ms, median "
        f"{np.median(kinds_ms):.2f} ms; inference + descriptor: mean {both.mean():.2f} ms, median {np.median(both):.2f} ms"
    )


if __name__ == "__main__":
    main()
