"""Paired A/B: EM1 / EM2 trained on the raw grasp vector vs the standardised one (evaluative.standardise_grasp).

Both variants are trained as the `train` stage trains them (workflow/scripts/train_evaluative.py: the config's
`evaluative` section validated by pipeline.config.validate_config, the run's pretrained backbone, the same
TrainConfig), on the same dataset of a finished run, with the same seeds: seed 0 of the A/B is the stage's own seed
(derive_seed(config seed, "train", model)), so the raw variant at seed 0 reproduces the run's model; seeds 1, 2, ...
are derive_seed(config seed, "train", model, "ab", k). Each trained network goes through a model file
(save_model / load_model, as predict_evaluative.py reads it) and predicts the test split. Scored on the kept test
grasps as the simulated evaluation scores them: accuracy at evaluative.threshold (Tables 5.3-5.4), mean within-scene
AUC and top-1 success of the re-ranking (pipeline.grasping.evaluation.diagnostics, as ranking_diagnostics).

    MUJOCO_GL=egl python benchmarks/ab_evaluative_standardise.py /work/runs/default_after [--seeds 3] [--threads 1]
        [--models em1 em2] [--config config.yaml] [--csv out.csv]

Prints the per-seed rows, then per model and variant the mean and spread (sample std) over seeds, then the paired
differences (standardised - raw, per seed, then mean and std). The run folder is only read.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd
import torch
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pipeline.config import validate_config  # noqa: E402
from pipeline.core.formats import read_parquet  # noqa: E402
from pipeline.core.seeds import derive_seed  # noqa: E402
from pipeline.grasping.evaluation import diagnostics as D  # noqa: E402
from pipeline.grasping.evaluation import simulated as SE  # noqa: E402
from pipeline.grasping.evaluative import dataset as DS  # noqa: E402
from pipeline.grasping.evaluative import model_files as MF  # noqa: E402
from pipeline.grasping.evaluative import networks as EV  # noqa: E402
from pipeline.grasping.evaluative import training as TRN  # noqa: E402

VARIANTS = {"raw": False, "standardised": True}
METRICS = ("accuracy", "auc", "top1")


def seeds_for(config: dict, model: str, n: int) -> list[int]:
    base = int(config.get("seed", 0))
    return [derive_seed(base, "train", model)] + [derive_seed(base, "train", model, "ab", k) for k in range(1, n)]


def train_and_predict(run: Path, p: dict, model: str, seed: int, standardise: bool, data: dict, tmp: Path):
    """The train stage's recipe (train_evaluative.py) for one (model, seed, variant), then predict_evaluative.py's."""
    spec = EV.ModelSpec(name=model, width=p["width"], image_size=p["image_size"], init=p["init"])
    backbone = run / "results/grasping/models" / f"{model}_backbone.pt" if p["init"] == "pretrain" else None
    net = EV.build_model(spec, backbone=str(backbone) if backbone else None, seed=seed)
    config = TRN.TrainConfig(epochs=p["epochs"], batch_size=p["batch_size"], lr=p["lr"], weight_decay=p["weight_decay"],
                             patience=p["patience"], seed=seed, threads=p["threads"], standardise_grasp=standardise)  # fmt: skip
    _, metrics = TRN.train(net, data["train"], data["val"], config)
    path = MF.save_model(net, tmp / f"{model}-{seed}-{int(standardise)}.pt", standardise_grasp=standardise)
    return TRN.predict(MF.load_model(path), data["test"]), len(metrics)


def score(test: pd.DataFrame, rows: pd.DataFrame, p_success: np.ndarray, threshold: float) -> dict:
    pred = pd.DataFrame({"scene_id": rows["scene_id"], "candidate_id": rows["candidate_id"], "p_success": p_success})
    s = D.scores(test, {"m": pred})["m"]
    d = D.diagnostics(test, {"m": s}, n_boot=10, ks=(1,)).iloc[0]
    acc = SE.confusion(test["label"].to_numpy(), s, threshold)["accuracy"]
    return {"accuracy": float(acc), "auc": float(d["auc"]), "top1": float(d["top1"]), "auc_scenes": int(d["auc_scenes"]),
            "scenes": int(d["scenes"])}  # fmt: skip


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path, help="a finished run folder (results/grasping/dataset, models/*_backbone.pt)")
    ap.add_argument("--config", type=Path, default=Path(__file__).resolve().parents[1] / "config.yaml")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--models", nargs="+", default=["em1", "em2"])
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--csv", type=Path, default=None)
    a = ap.parse_args(argv)
    torch.set_num_threads(a.threads)
    config = validate_config(yaml.safe_load(a.config.read_text()))
    p = dict(config["evaluative"], threads=a.threads)
    ds = a.run / "results/grasping/dataset"
    data = {part: DS.load_grasp_data(str(ds / "train.parquet"), str(ds / "train_views.parquet"), part)
            for part in ("train", "val")}  # fmt: skip
    data["test"] = DS.load_grasp_data(str(ds / "test.parquet"), str(ds / "test_views.parquet"))
    test = read_parquet(ds / "test.parquet").drop(columns=["grasp"])
    print(f"train {len(data['train'])}, val {len(data['val'])}, test {len(data['test'])} grasps; "
          f"{test['scene_id'].nunique()} test scenes", flush=True)  # fmt: skip
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for model in a.models:
            for k, seed in enumerate(seeds_for(config, model, a.seeds)):
                for variant, standardise in VARIANTS.items():
                    t0 = time.monotonic()
                    ps, epochs = train_and_predict(a.run, p, model, seed, standardise, data, Path(tmp))
                    r = {"model": model, "seed_index": k, "seed": seed, "variant": variant, "epochs": epochs,
                         **score(test, data["test"].rows, ps, float(p["threshold"])), "seconds": time.monotonic() - t0}  # fmt: skip
                    if k == 0 and not standardise:  # the run's own model, retrained: should match its predictions
                        ref = a.run / "results/grasping/predictions" / model / "test.parquet"
                        if ref.exists():
                            old = read_parquet(ref)
                            r["max_diff_vs_run"] = float(np.abs(old["p_success"].to_numpy() - ps).max())
                    rows.append(r)
                    print(" ".join(f"{k}={v:.4f}" if isinstance(v, float) else f"{k}={v}" for k, v in r.items()),
                          flush=True)  # fmt: skip
    df = pd.DataFrame(rows)
    if a.csv:
        df.to_csv(a.csv, index=False)
    print_tables(df)
    return 0


def print_tables(df: pd.DataFrame) -> None:
    pd.set_option("display.width", 200)
    print("\nper variant: mean (std over seeds)")
    g = df.groupby(["model", "variant"])[list(METRICS)]
    summary = g.mean().round(4).astype(str) + " (" + g.std(ddof=1).round(4).astype(str) + ")"
    print(summary.to_string())
    print("\npaired differences, standardised - raw (per seed; then mean and std)")
    w = df.pivot_table(index=["model", "seed_index"], columns="variant", values=list(METRICS))
    diff = pd.DataFrame({m: w[(m, "standardised")] - w[(m, "raw")] for m in METRICS})
    print(diff.round(4).to_string())
    dg = diff.groupby(level="model")
    print((dg.mean().round(4).astype(str) + " (" + dg.std(ddof=1).round(4).astype(str) + ")").to_string())


if __name__ == "__main__":
    raise SystemExit(main())
