"""Paired A/B of multi-view training pairs (evaluative.train_views; beyond the thesis, which pairs each executed
grasp with its one associated view, 5.3.3 step 5): arm A (K = 1) is today's dataset, each training grasp in its
assigned view; arm K adds, for each grasp of the train part, K-1 other views of its scene drawn without replacement
by a seeded rng (pipeline.grasping.evaluative.multiview.pair_views: the grasp vector in that view's camera frame,
the same label, every row of the grasp weighing 1/K of its weight). The val part is today's in both arms, so the
checkpoint selection sees the same thing; test is the run's test.parquet as it is.

From a finished run (results/grasping; only read), the train stage's call (workflow/scripts/train_evaluative.py):
the run's pretrained backbones models/{model}_backbone.pt, the config's `evaluative` settings (standardise_grasp
resolved per network), the stage seed of each evaluative.seeds entry, pipeline.grasping.evaluative.training.train;
scored by pipeline.grasping.evaluation.diagnostics (mean within-scene AUC, top-1) on the val and test scenes.

DECISION RULE (fixed before the runs): adopt arm K if its mean validation within-scene AUC is above arm A's for
both EM1 and EM2 AND its mean test top-1 is not below arm A's for either network.

    nice -n 10 python benchmarks/ab_train_views.py RUN_DIR --k 1 4 [--seeds 0 1 2] [--models em1 em2] [--csv out.csv]
    python benchmarks/ab_train_views.py --tables k1.csv k4.csv   (the tables of earlier runs' rows; RUN_DIR unused)

Prints the rows, per network and arm the mean ± 95 % t half-width over seeds, the paired per-seed differences
against K = 1, the training CPU seconds and the decision.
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

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from ab_pretrain_task import mean_t, train_seed  # noqa: E402  (the train stage's seeds, mean ± 95 % t)
from ab_pretrain_task import ranking as score  # noqa: E402  (ranking_diagnostics' AUC and top-1)

from pipeline.config import validate_config  # noqa: E402
from pipeline.core.formats import read_parquet  # noqa: E402
from pipeline.core.seeds import rng_for  # noqa: E402
from pipeline.grasping.evaluation import diagnostics as D  # noqa: E402
from pipeline.grasping.evaluative import dataset as DS  # noqa: E402
from pipeline.grasping.evaluative import multiview as MV  # noqa: E402
from pipeline.grasping.evaluative import networks as EV  # noqa: E402
from pipeline.grasping.evaluative import training as TRN  # noqa: E402

METRICS = ("val_auc", "test_auc", "test_top1")


def setup(run: Path, config_path: Path, threads: int):
    """(validated config, the run's dataset directory, {val, test: GraspData}, the train part's rows)."""
    torch.set_num_threads(threads)
    config = validate_config(yaml.safe_load(config_path.read_text()))
    ds = run / "results/grasping/dataset"
    tr, vi = str(ds / "train.parquet"), str(ds / "train_views.parquet")
    data = {"val": DS.load_grasp_data(tr, vi, "val"), "test": DS.load_grasp_data(str(ds / "test.parquet"),
                                                                                   str(ds / "test_views.parquet"))}  # fmt: skip
    grasps = read_parquet(tr)
    return config, ds, data, grasps[grasps["part"] == "train"].reset_index(drop=True)


def gm_scores(data: dict) -> dict:
    """GM's log-likelihood ranking on the val and test parts (ranking_diagnostics' `gm` row)."""
    out = {}
    for part in ("val", "test"):
        rows = data[part].rows
        d = D.diagnostics(rows, {"gm": D.scores(rows, {})["gm"]}, n_boot=10, ks=(1,)).iloc[0]
        out |= {f"{part}_auc": float(d["auc"]), f"{part}_top1": float(d["top1"])}
    return out


def train_and_score(config: dict, ds: Path, model: str, k: int, train: DS.GraspData, data: dict) -> dict:
    """train[model] on `train` (the stage's settings and seed for evaluative.seeds entry k), scored on val / test."""
    p, seeds = config["evaluative"], [int(s) for s in config["evaluative"]["seeds"]]
    seed = train_seed(int(config["seed"]), model, k, seeds[0])
    sg = p["standardise_grasp"]
    sg = bool(sg.get(model, False)) if isinstance(sg, dict) else bool(sg)
    spec = EV.ModelSpec(name=model, width=p["width"], image_size=p["image_size"], init=p["init"])
    backbone = str(ds.parent / f"models/{model}_backbone.pt") if p["init"] == "pretrain" else None
    net = EV.build_model(spec, backbone=backbone, seed=seed)
    tc = TRN.TrainConfig(epochs=p["epochs"], batch_size=p["batch_size"], lr=p["lr"], weight_decay=p["weight_decay"],
                         patience=p["patience"], seed=seed, threads=torch.get_num_threads(), standardise_grasp=sg,
                         select_on=p["select_on"])  # fmt: skip
    t0, c0 = time.monotonic(), time.process_time()
    _, log = TRN.train(net, train, data["val"], tc)
    r = {"seed": seed, "epochs": len(log), "train_rows": len(train),
         "cpu_s": time.process_time() - c0, "wall_s": time.monotonic() - t0}  # fmt: skip
    for part in ("val", "test"):
        s = score(data[part].rows, TRN.predict(net, data[part]))
        r |= {f"{part}_auc": s["auc"], f"{part}_top1": s["top1"]}
    return r


def views_data(grasps: pd.DataFrame, views_path: Path) -> DS.GraspData:
    """GraspData of DATASET_SCHEMA rows with the views they use."""
    v = read_parquet(views_path)
    used = pd.MultiIndex.from_frame(grasps[["scene_id", "view"]].astype({"view": np.int64}))
    v = v[pd.MultiIndex.from_frame(v[["scene_id", "view"]].astype({"view": np.int64})).isin(used)]
    return DS.grasp_data(grasps, v.reset_index(drop=True))


def scene_tables(run: Path, split: str) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(candidates: scene_id, candidate_id, waypoints; cams: scene_id, view, eye, quat) of a split's scenes."""
    r = run / "results/grasping"
    cands = pd.concat([read_parquet(f, columns=["scene_id", "candidate_id", "waypoints"])
                       for f in sorted((r / f"candidates/{split}").glob("*.parquet"))])  # fmt: skip
    cams = pd.concat([read_parquet(f, columns=["scene_id", "view", "eye", "quat"])
                      for f in sorted((r / f"views/{split}").glob("*.parquet"))])  # fmt: skip
    return cands, cams[cams["view"] >= 0].reset_index(drop=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path, nargs="?")
    ap.add_argument("--config", type=Path, default=Path(__file__).resolve().parents[1] / "config.yaml")
    ap.add_argument("--k", nargs="+", type=int, default=[1, 4])
    ap.add_argument("--seeds", nargs="+", type=int, default=None, help="evaluative.seeds entries (default: all)")
    ap.add_argument("--models", nargs="+", default=["em1", "em2"])
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--csv", type=Path, default=None)
    ap.add_argument(
        "--tables", nargs="+", type=Path, help="only print the tables of these rows' CSVs (K = 1 among them)"
    )
    a = ap.parse_args(argv)
    if a.tables:
        print_tables(pd.concat([pd.read_csv(p) for p in a.tables], ignore_index=True))
        return 0
    config, ds, data, train_rows = setup(a.run, a.config, a.threads)
    cands, cams = scene_tables(a.run, "train")
    seeds = a.seeds or [int(s) for s in config["evaluative"]["seeds"]]
    print(f"{len(train_rows)} train / {len(data['val'])} val / {len(data['test'])} test grasps; GM {gm_scores(data)}")
    rows = []
    for k in a.k:
        for s in seeds:
            # the pairing draw: one per (K, seed entry), the same for both networks
            g = MV.pair_views(train_rows, cands, cams, k, rng_for(int(config["seed"]), "train_views", k, s))
            train = views_data(g, ds / "train_views.parquet")
            for model in a.models:
                r = {"model": model, "K": k, "seed_index": s} | train_and_score(config, ds, model, s, train, data)
                rows.append(r)
                print(
                    " ".join(f"{c}={v:.4f}" if isinstance(v, float) else f"{c}={v}" for c, v in r.items()), flush=True
                )
                if a.csv:
                    pd.DataFrame(rows).to_csv(a.csv, index=False)
    print_tables(pd.DataFrame(rows))
    return 0


def print_tables(df: pd.DataFrame) -> None:
    pd.set_option("display.width", 200)
    print("\nper model and arm: mean ± 95 % t half-width over seeds")
    print(df.groupby(["model", "K"])[[*METRICS, "cpu_s"]].agg(mean_t).to_markdown())
    w = df.pivot_table(index=["model", "seed_index"], columns="K", values=list(METRICS))
    for k in sorted(set(df["K"]) - {1}):
        diff = pd.DataFrame({m: w[(m, k)] - w[(m, 1)] for m in METRICS})
        print(f"\npaired differences, K = {k} - K = 1 (per seed; then mean ± 95 % t)")
        print(diff.round(4).to_markdown())
        print(diff.groupby(level="model").agg(mean_t).to_markdown())
        means = diff.groupby(level="model").mean()
        adopt = bool((means["val_auc"] > 0).all() and (means["test_top1"] >= 0).all() and len(means) == 2)
        print(f"\ndecision K = {k} (val AUC up for both and test top-1 not down for either): "
              f"{'adopt' if adopt else 'not adopted'}")  # fmt: skip


if __name__ == "__main__":
    raise SystemExit(main())
