"""The three backbone initialisations of the evaluative networks compared once on the dataset
the default profile built (results/grasping/dataset/): `pretrain` (the pretrain_backbone stage's weights,
results/grasping/models/{model}_backbone.pt), `scratch`, and `imagenet` when a torchvision state dict file is
given. Same data, same optimisation settings (the `evaluative` section of config.yaml), one seed; prints per
(init, model) the best validation loss, test accuracy, recalls and top-grasp success, and the training time.
Not in the default DAG (it trains 4-6 networks); numbers go in docs/evaluative.md.

    .venv/bin/python benchmarks/bench_evaluative_inits.py [--epochs 10] [--imagenet-em1 vgg16.pth --imagenet-em2 resnet50.pth]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import pandas as pd  # noqa: E402
import yaml  # noqa: E402

from pipeline.config import validate_config  # noqa: E402
from pipeline.core.tables import to_markdown  # noqa: E402
from pipeline.grasping.evaluation import simulated as SE  # noqa: E402
from pipeline.grasping.evaluative import dataset as DS  # noqa: E402
from pipeline.grasping.evaluative import networks as EV  # noqa: E402
from pipeline.grasping.evaluative import training as TRN  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--results", default=str(ROOT / "results" / "grasping"))
    ap.add_argument("--epochs", type=int, default=None, help="override evaluative.epochs")
    ap.add_argument("--models", nargs="+", default=["em1", "em2"])
    ap.add_argument("--inits", nargs="+", default=["pretrain", "scratch", "imagenet"])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--imagenet-em1", default="")
    ap.add_argument("--imagenet-em2", default="")
    a = ap.parse_args()
    p = validate_config(yaml.safe_load((ROOT / "config.yaml").read_text()))["evaluative"]
    ds = Path(a.results) / "dataset"
    train = DS.load_grasp_data(ds / "train.parquet", ds / "train_views.parquet", "train")
    val = DS.load_grasp_data(ds / "train.parquet", ds / "train_views.parquet", "val")
    test = DS.load_grasp_data(ds / "test.parquet", ds / "test_views.parquet")
    config = TRN.TrainConfig(epochs=a.epochs or p["epochs"], batch_size=p["batch_size"], lr=p["lr"],
                            weight_decay=p["weight_decay"], patience=p["patience"], seed=a.seed, threads=p["threads"])  # fmt: skip
    rows = []
    for init in a.inits:
        for m in a.models:
            backbone = {"pretrain": str(Path(a.results) / "models" / f"{m}_backbone.pt"), "scratch": None,
                        "imagenet": getattr(a, f"imagenet_{m}") or None}[init]  # fmt: skip
            if init != "scratch" and not (backbone and Path(backbone).exists()):
                print(f"{init} {m}: no backbone weights ({backbone}), skipped")
                continue
            spec = EV.ModelSpec(name=m, width=p["width"], image_size=p["image_size"], init=init)
            net = EV.build_model(spec, backbone=backbone, seed=a.seed)
            t = time.perf_counter()
            _, metrics = TRN.train(net, train, val, config)
            seconds = time.perf_counter() - t
            pred = test.rows[["scene_id", "candidate_id"]].assign(p_success=TRN.predict(net, test))
            out = SE.evaluate(test.rows, {m: pred})
            conf = out["confusion"].iloc[0]
            top = out["top_grasp"].set_index("method")
            arch = SE.ARCHITECTURE[m]
            rows.append({"init": init, "model": m, "seed": a.seed, "epochs_run": len(metrics),
                         "best_val_loss": float(metrics["val_loss"].min()), "test_accuracy": conf["accuracy"],
                         "recall_success": conf["recall_success"], "recall_failure": conf["recall_failure"],
                         f"top_{arch}": top.loc[arch, "top_rate"], "top_gm": top.loc["gm", "top_rate"],
                         "scenes": int(top.loc[arch, "top_scenes"]), "train_s": seconds})  # fmt: skip
            print(pd.DataFrame(rows[-1:]).to_string(index=False), flush=True)
    print(to_markdown(pd.DataFrame(rows), title="Backbone initialisations (default profile data)", digits=3))


if __name__ == "__main__":
    main()
