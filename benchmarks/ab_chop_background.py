"""A/B: CHOP's noise removal on M-RBI (Section 3.5.1): background parts per layer and accuracy, per variant.

On the default profile's mnist_rbi splits (the `prepare_shapes` stage's seed, the `mine_layer` and `classify`
seeds; CHOP alone, 5 seeded splits unless --repeats): per variant, learn the vocabulary on the training images,
measure per layer the fraction of realisations and of parts that are background (`pipeline.experiments.background`;
the digit mattes recomputed with the same seed), infer on every image and classify with the Section 3.5 descriptor.
Variants (chop config keys): default (MDL selection, numBest 100); `num_best: 0` (no part limit); `selection:
frequency` (no MDL selection); both; and layer-1 thresholds T, chosen per split by the descriptor's 3-fold CV score
inside the training split (the `threshold_cv` row). Prints markdown tables; --json writes every row.

    nice -n 15 .venv/bin/python benchmarks/ab_chop_background.py --variants default no_limit --json out.json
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

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

VARIANTS = {
    "default": {},
    "no_limit": {"num_best": 0},
    "no_mdl": {"selection": "frequency"},
    "no_mdl_no_limit": {"selection": "frequency", "num_best": 0},
    "t0.10": {"threshold": 0.10},
    "t0.25": {"threshold": 0.25},
    "t0.35": {"threshold": 0.35},
    "limit_200": {"num_best": 200},
}


def run_variant(name, over, config, data, mattes, classify, seeds, log, score=True):
    from pipeline.chop import features, inference, layers
    from pipeline.chop.vocabulary import Vocabulary
    from pipeline.experiments import background as BG
    from pipeline.experiments import classification as cl
    from pipeline.experiments import descriptor as DESC

    meta, images = data.table, data.images
    ids = meta.id.to_numpy()
    split = meta.split.to_numpy()
    params = layers.Params.from_dict({**config["chop"], **over, "seed": seeds["mine_layer"]})
    t0 = time.perf_counter()
    l1 = features.extract_with(images, ids, params)
    train_ids = ids[split == "train"]
    reals, parts, modes, _status = layers.learn(l1[l1.image.isin(train_ids)], params)
    t1 = time.perf_counter()
    row_of = pd.Series(np.arange(len(ids)), index=ids)
    masks = BG.foreground_masks(mattes)
    n_parts = parts.groupby("layer").size().reindex(range(1, len(reals) + 1), fill_value=0).tolist()
    bg = BG.layer_fractions(reals, row_of[reals[0].image].to_numpy(), masks, n_parts=n_parts)
    if not score:  # the background measure alone
        log(f"{name}: parts {n_parts}; learn {t1 - t0:.0f} s\n{bg.round(3).to_string(index=False)}")
        return {"variant": name, "chop": over, "parts": n_parts, "background": bg.to_dict(orient="list")}
    real = inference.infer(l1, Vocabulary(parts, modes, params), image_ids=ids)
    t2 = time.perf_counter()
    ppl = parts.groupby("layer").size().to_dict()
    blocks, _, _ = DESC.config_blocks(real, ids, train_ids, ppl, images.shape[1:], classify["pyramid"])
    inputs = cl.Inputs(images, meta.label.to_numpy(), split, chop_blocks=blocks)
    res = cl.compare("mnist_rbi", inputs, {**classify, "methods": ["chop"]}, seeds["classify"])
    t3 = time.perf_counter()
    cv = [json.loads(s)["cv"] for s in res.setting]
    log(f"{name}: {100 * res.accuracy.mean():.2f} ± {100 * res.accuracy.std(ddof=1):.2f}; parts {n_parts}; "
        f"learn {t1 - t0:.0f} s, infer {t2 - t1:.0f} s, classify {t3 - t2:.0f} s")  # fmt: skip
    log(bg.round(3).to_string(index=False))
    return {
        "variant": name,
        "chop": over,
        "accuracy": res.accuracy.tolist(),
        "cv": cv,
        "parts": n_parts,
        "background": bg.to_dict(orient="list"),
        "seconds": {"learn": t1 - t0, "infer": t2 - t1, "classify": t3 - t2},
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    ap.add_argument("--repeats", type=int, default=None, help="seeded splits (default: the config's)")
    ap.add_argument("--json", default=None, help="append each variant's row to this JSON-lines file")
    ap.add_argument("--no-classify", action="store_true", help="the background measure alone (no accuracy)")
    args = ap.parse_args()

    import yaml

    from pipeline.config import validate_config
    from pipeline.core.seeds import derive_seed, rng_for
    from pipeline.shapes import datasets as shapes

    config = validate_config(yaml.safe_load((ROOT / "config.yaml").read_text()))
    seed = int(config["seed"])
    size = config["shapes"]["sizes"]["mnist_rbi"]
    data, mattes = shapes.mnist_rbi_with_mattes(
        ROOT / "resources", size["train"], size["test"], rng_for(seed, "prepare_shapes", "mnist_rbi"), 28
    )
    classify = copy.deepcopy(config["chop_eval"]["classify"])
    if args.repeats:
        classify["repeats"] = args.repeats
    seeds = {k: derive_seed(seed, k, "mnist_rbi") for k in ("mine_layer", "classify")}

    def log(msg: str) -> None:
        print(msg, file=sys.stderr, flush=True)

    for name in args.variants:
        row = run_variant(name, VARIANTS[name], config, data, mattes, classify, seeds, log, not args.no_classify)
        if args.json:
            with open(args.json, "a") as f:
                f.write(json.dumps(row) + "\n")


if __name__ == "__main__":
    main()
