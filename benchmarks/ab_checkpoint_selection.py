"""Paired A/B of the checkpoint train[model] keeps (thesis 5.5): the epoch with the best validation loss
(`evaluative.select_on: loss`) against the best validation mean within-scene AUC (`scene_auc`). Same dataset, same
pretrained backbones, same seeds, same loss (Eq. 5.9, balanced); only the kept epoch (and where patience stops)
differ. The train stage's call is reproduced (workflow/scripts/train_evaluative.py; config.yaml validated, the
stage seed derive_seed(config seed + SEED, "train", model): SEED 0 is the run's own), each network then predicts the run's test.parquet as it is (its
assigned views, the same for both arms) and is scored by pipeline.grasping.evaluation.diagnostics: mean
within-scene AUC and top-1 over the test scenes. Prints one row per (network, arm, seed) and the mean and spread
(sample standard deviation) over the seeds; with --out, writes the rows as CSV.

    MUJOCO_GL=egl .venv/bin/python benchmarks/ab_checkpoint_selection.py RUN_DIR --seeds 0 1 2 [--models em1 em2]
"""

from __future__ import annotations

import argparse
import logging
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import pandas as pd  # noqa: E402
import torch  # noqa: E402
import yaml  # noqa: E402

from pipeline.config import validate_config  # noqa: E402
from pipeline.core.seeds import derive_seed  # noqa: E402
from pipeline.grasping.evaluation import diagnostics as D  # noqa: E402
from pipeline.grasping.evaluative import dataset as DS  # noqa: E402
from pipeline.grasping.evaluative import model_files as MF  # noqa: E402
from pipeline.grasping.evaluative import networks as EV  # noqa: E402
from pipeline.grasping.evaluative import training as TRN  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent


def kept_epoch(log: pd.DataFrame, col: str, larger: bool, patience: int) -> tuple[int, int]:
    """(kept epoch, epochs run) of training.fit's rule on a full log: strictly better (an exact tie: a lower
    validation loss) resets the count, `patience` epochs without a better value stop."""
    best, best_loss, bad, kept = float("inf"), float("inf"), 0, int(log["epoch"].iloc[0])
    for e, x, loss in zip(log["epoch"], log[col], log["val_loss"]):
        v = -x if larger else x
        if v < best or (v == best and loss < best_loss):
            best, best_loss, bad, kept = v, loss, 0, int(e)
        else:
            bad += 1
        if patience and bad >= patience:
            return kept, int(e)
    return kept, int(log["epoch"].iloc[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path)
    ap.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    ap.add_argument("--models", nargs="+", default=["em1", "em2"])
    ap.add_argument("--arms", nargs="+", default=["loss", "scene_auc"])
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--out", type=Path, help="CSV of the rows, rewritten after each run")
    args = ap.parse_args()
    logging.basicConfig(level=logging.WARNING)
    torch.set_num_threads(args.threads)
    config = validate_config(yaml.safe_load((ROOT / "config.yaml").read_text()))
    p = config["evaluative"]
    r = args.run / "results/grasping"
    g, v = str(r / "dataset/train.parquet"), str(r / "dataset/train_views.parquet")
    train, val = DS.load_grasp_data(g, v, "train"), DS.load_grasp_data(g, v, "val")
    test_data = DS.load_grasp_data(str(r / "dataset/test.parquet"), str(r / "dataset/test_views.parquet"))
    test = test_data.rows
    print(f"{len(train)} train / {len(val)} val / {len(test)} test grasps, {test['scene_id'].nunique()} test scenes")
    rows = []
    for seed in args.seeds:
        for name in args.models:
            stage_seed = derive_seed(int(config["seed"]) + seed, "train", name)  # seed 0: the run's own
            spec = EV.ModelSpec(name=name, width=p["width"], image_size=p["image_size"], init=p["init"])
            backbone = str(r / f"models/{name}_backbone.pt") if p["init"] == "pretrain" else None
            model = EV.build_model(spec, backbone=backbone, seed=stage_seed)
            # One run per (network, seed) through every epoch, the weights of each epoch kept: the trajectory does
            # not depend on select_on (the epoch order derives from (seed, epoch), evaluation draws no random
            # numbers), so each arm's early stop and kept epoch are replayed on it exactly (`kept_epoch`).
            cfg = TRN.TrainConfig(epochs=p["epochs"], batch_size=p["batch_size"], lr=p["lr"],
                                  weight_decay=p["weight_decay"], patience=0, seed=stage_seed, threads=args.threads)  # fmt: skip
            states = {}
            t0 = time.monotonic()

            def keep(row, model=model, states=states):
                states[row["epoch"]] = MF.cpu_state(model.state_dict())

            _, log = TRN.train(model, train, val, cfg, callback=keep)
            seconds = time.monotonic() - t0
            for arm in args.arms:
                col, larger = TRN.SELECT_ON[arm]
                kept, run = kept_epoch(log, col, larger, p["patience"])
                model.load_state_dict(states[kept])
                d = D.diagnostics(test, {arm: TRN.predict(model, test_data)}).iloc[0]
                at = log.set_index("epoch").loc[kept]
                row = {"network": name, "arm": arm, "seed": seed, "kept_epoch": kept, "epochs_run": run,
                       "val_loss": at.val_loss, "val_scene_auc": at.val_scene_auc, "test_auc": d.auc,
                       "test_top1": d.top1, "seconds_all_epochs": seconds}  # fmt: skip
                rows.append(row)
                print(
                    pd.DataFrame([row]).to_string(index=False, header=len(rows) == 1, float_format="%.3f"), flush=True
                )
            if args.out:
                pd.DataFrame(rows).to_csv(args.out, index=False)
    out = pd.DataFrame(rows)
    if args.out:
        out.to_csv(args.out, index=False)
    agg = out.groupby(["network", "arm"]).agg(test_auc=("test_auc", "mean"), test_auc_sd=("test_auc", "std"),
                                             test_top1=("test_top1", "mean"), test_top1_sd=("test_top1", "std"),
                                             kept_epoch=("kept_epoch", "mean"), seeds=("seed", "size"))  # fmt: skip
    print("\nmean and sample sd over seeds\n" + agg.to_string(float_format="%.3f"))


if __name__ == "__main__":
    main()
