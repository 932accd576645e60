"""Paired A/B of the backbone pretraining task (evaluative.pretrain.task): `class` (the object class through global
pooling) vs `class_map` (the class and the view's coarse depth / curvature map from the whole feature map,
pipeline.grasping.evaluative.pretraining), EM1 and EM2, the same dataset, splits and seeds in both arms.

From a finished run's dataset (results/grasping/dataset; only read), with the pipeline's own seeds: per model the
backbone is pretrained once per arm as pretrain_backbone does (its stage seed and view draw), then EM1 / EM2 trained
for every evaluative.seeds entry k as train / train_seed train them (seed (seed, train, model) for the first,
(seed, train, model, seed, k) after), and scored on the validation and test parts: mean within-scene AUC and top-1
success (pipeline.grasping.evaluation.diagnostics). With --class-from-run the `class` arm is not retrained but read
from the run's own predictions (predictions/{model}/, predictions/seeds/{k}/{model}/): the same recipe, so the same
numbers (retrained here, EM1's first seed reproduced the run's val and test AUC and top-1 to the fourth digit).

    nice -n 10 python benchmarks/ab_pretrain_task.py /work/final2 [--class-from-run] [--models em1 em2] [--csv out.csv]

Prints the per-run rows, then per model and arm the mean +- 95 % t half-width over seeds, the paired differences
(class_map - class) and the decision rule fixed before the runs: switch to class_map only if the mean validation
AUC rises for both networks and the mean test top-1 falls for neither.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import torch
import yaml
from scipy import stats

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pipeline.config import validate_config  # noqa: E402
from pipeline.core.formats import read_parquet  # noqa: E402
from pipeline.core.seeds import derive_seed, rng_for  # noqa: E402
from pipeline.grasping.evaluation import diagnostics as D  # noqa: E402
from pipeline.grasping.evaluative import dataset as DS  # noqa: E402
from pipeline.grasping.evaluative import networks as EV  # noqa: E402
from pipeline.grasping.evaluative import pretraining as PRE  # noqa: E402
from pipeline.grasping.evaluative import training as TRN  # noqa: E402
from pipeline.objects.classes import CLASSES  # noqa: E402

ARMS = ("class", "class_map")
METRICS = ("val_auc", "test_auc", "test_top1")


def ranking(rows: pd.DataFrame, p: np.ndarray) -> dict:
    pred = pd.DataFrame({"scene_id": rows["scene_id"], "candidate_id": rows["candidate_id"], "p_success": p})
    d = D.diagnostics(rows, {"m": D.scores(rows, {"m": pred})["m"]}, n_boot=10, ks=(1,)).iloc[0]
    return {"auc": float(d["auc"]), "top1": float(d["top1"])}


def train_seed(base: int, model: str, k: int, first: int) -> int:
    """The train stage's seed for evaluative.seeds entry k (train_evaluative.py's Stage)."""
    return derive_seed(base, "train", model) if k == first else derive_seed(base, "train", model, "seed", k)


def from_run(run: Path, model: str, k: int, first: int, data: dict) -> dict:
    """The run's own class-pretrained network's scores for seed k, from its prediction files."""
    root = run / "results/grasping/predictions" / ("" if k == first else f"seeds/{k}")
    out = {}
    for part in ("val", "test"):
        pred = read_parquet(root / model / f"{part}.parquet")
        rows = data[part].rows
        p = rows[["scene_id", "candidate_id"]].merge(
            pred, on=["scene_id", "candidate_id"], how="left", validate="one_to_one"
        )
        s = ranking(rows, p["p_success"].to_numpy())
        out |= {f"{part}_auc": s["auc"], f"{part}_top1": s["top1"]}
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path)
    ap.add_argument("--config", type=Path, default=Path(__file__).resolve().parents[1] / "config.yaml")
    ap.add_argument("--models", nargs="+", default=["em1", "em2"])
    ap.add_argument("--class-from-run", action="store_true", help="read the class arm from the run's predictions")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--csv", type=Path, default=None)
    a = ap.parse_args(argv)
    torch.set_num_threads(a.threads)
    config = validate_config(yaml.safe_load(a.config.read_text()))
    p, base = config["evaluative"], int(config["seed"])
    pre, seeds = p["pretrain"], [int(k) for k in p["seeds"]]
    ds = a.run / "results/grasping/dataset"
    tr, vi = str(ds / "train.parquet"), str(ds / "train_views.parquet")
    data = {part: DS.load_grasp_data(tr, vi, part) for part in ("train", "val")}
    data["test"] = DS.load_grasp_data(str(ds / "test.parquet"), str(ds / "test_views.parquet"))
    rows = []

    def emit(r: dict) -> None:
        rows.append(r)
        print(" ".join(f"{k}={v:.4f}" if isinstance(v, float) else f"{k}={v}" for k, v in r.items()), flush=True)
        if a.csv:
            pd.DataFrame(rows).to_csv(a.csv, index=False)

    for model in a.models:
        rng = rng_for(base, "pretrain_backbone", model)  # the stage's view draw (Stage.rng), both arms
        views = {part: DS.views_only(DS.load_grasp_data(tr, vi, part, all_views=True), pre["max_views"], rng)
                 for part in ("train", "val")}  # fmt: skip
        sg = p["standardise_grasp"]
        sg = bool(sg.get(model, False)) if isinstance(sg, dict) else bool(sg)
        for arm in ARMS:
            if arm == "class" and a.class_from_run:
                for k in seeds:
                    emit({"model": model, "arm": arm, "seed_index": k, "seed": train_seed(base, model, k, seeds[0]),
                          "source": "run", **from_run(a.run, model, k, seeds[0], data)})  # fmt: skip
                continue
            t0 = time.monotonic()
            cfg = TRN.TrainConfig(epochs=pre["epochs"], batch_size=pre["batch_size"], lr=pre["lr"], patience=0,
                                  seed=derive_seed(base, "pretrain_backbone", model), threads=a.threads)  # fmt: skip
            state, plog = PRE.pretrain_backbone(model, p["width"], p["image_size"], views["train"], views["val"],
                                                cfg, n_classes=len(CLASSES), task=arm)  # fmt: skip
            print(f"pretrained {model} ({arm}) in {time.monotonic() - t0:.0f} s, val acc "
                  f"{plog['val_acc'].iloc[-1]:.3f}", flush=True)  # fmt: skip
            for k in seeds:
                t0 = time.monotonic()
                seed = train_seed(base, model, k, seeds[0])
                spec = EV.ModelSpec(name=model, width=p["width"], image_size=p["image_size"], init=p["init"])
                net = EV.build_model(spec, backbone=state, seed=seed)
                tc = TRN.TrainConfig(epochs=p["epochs"], batch_size=p["batch_size"], lr=p["lr"],
                                     weight_decay=p["weight_decay"], patience=p["patience"], seed=seed,
                                     threads=a.threads, standardise_grasp=sg, select_on=p["select_on"])  # fmt: skip
                _, log = TRN.train(net, data["train"], data["val"], tc)
                r = {"model": model, "arm": arm, "seed_index": k, "seed": seed, "source": "here", "epochs": len(log)}
                for part in ("val", "test"):
                    s = ranking(data[part].rows, TRN.predict(net, data[part]))
                    r |= {f"{part}_auc": s["auc"], f"{part}_top1": s["top1"]}
                emit(r | {"seconds": time.monotonic() - t0})
    print_tables(pd.DataFrame(rows))
    return 0


def mean_t(v: pd.Series) -> str:
    v = v.dropna().to_numpy(float)
    h = stats.t.ppf(0.975, len(v) - 1) * v.std(ddof=1) / np.sqrt(len(v)) if len(v) > 1 else np.nan
    return f"{v.mean():.3f} ± {h:.3f}"


def print_tables(df: pd.DataFrame) -> None:
    pd.set_option("display.width", 200)
    print("\nper model and arm: mean ± 95 % t half-width over seeds")
    print(df.groupby(["model", "arm"])[list(METRICS)].agg(mean_t).to_string())
    w = df.pivot_table(index=["model", "seed_index"], columns="arm", values=list(METRICS))
    diff = pd.DataFrame({m: w[(m, "class_map")] - w[(m, "class")] for m in METRICS})
    print("\npaired differences, class_map - class (per seed; then mean ± 95 % t)")
    print(diff.round(4).to_string())
    print(diff.groupby(level="model").agg(mean_t).to_string())
    means = diff.groupby(level="model").mean()
    switch = bool((means["val_auc"] > 0).all() and (means["test_top1"] >= 0).all())
    print(f"\ndecision (val AUC up for both and test top-1 not down for either): {'class_map' if switch else 'class'}")


if __name__ == "__main__":
    raise SystemExit(main())
