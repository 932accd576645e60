"""Paired A/B of the networks' crop (evaluative.crop): the thesis's middle crop (`centre`) vs the object-centred
metric crop (`object`), and the object's size in the network input per class under each.

From a finished run's stage outputs (scenes, views, candidates, rollouts, the object catalogue; only read), the
dataset is rebuilt per arm with `build_split` as build_dataset builds it (the same rng seed per split, so both arms
have the same grasps, parts and weights: checked), the backbone pretrained per arm and model as pretrain_backbone
does (its stage seed), then EM1 / EM2 trained as the train stage trains them (seed 0: the stage's own seed, then
derive_seed(seed, "train", model, "ab", k)) and scored on the validation and test parts: mean within-scene AUC and
top-1 success (pipeline.grasping.evaluation.diagnostics).

    nice -n 10 python benchmarks/ab_crop.py /work/final [--seeds 3] [--first-seed 0] [--size-m 0.18] [--csv out.csv]
        [--measure-only]
"""

from __future__ import annotations

import argparse
import glob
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
from pipeline.core.seeds import derive_seed, rng_for  # noqa: E402
from pipeline.grasping.evaluation import diagnostics as D  # noqa: E402
from pipeline.grasping.evaluative import dataset as DS  # noqa: E402
from pipeline.grasping.evaluative import inputs as INP  # noqa: E402
from pipeline.grasping.evaluative import model_files as MF  # noqa: E402
from pipeline.grasping.evaluative import networks as EV  # noqa: E402
from pipeline.grasping.evaluative import pretraining as PRE  # noqa: E402
from pipeline.grasping.evaluative import training as TRN  # noqa: E402
from pipeline.objects.classes import CLASSES  # noqa: E402

VIEW_COLS = ["scene_id", "view", "reference", "eye", "quat", *INP.CAMERA_COLUMNS, "image_size", "image"]


def read(run: Path, stage: str, split: str, cols=None) -> pd.DataFrame:
    files = sorted(glob.glob(str(run / f"results/grasping/{stage}/{split}/*.parquet")))
    return pd.concat([read_parquet(f, cols) for f in files], ignore_index=True)


def build(run: Path, config: dict, crop: dict) -> dict[str, DS.BuiltSplit]:
    catalog = read_parquet(run / "results/objects/objects.parquet")
    params = dict(config["evaluative"], crop=crop)
    out = {}
    for split in ("train", "test"):
        rng = rng_for(int(config["seed"]), "build_dataset", split)  # the stage's own rng (Stage.rng)
        out[split] = DS.build_split(split, read(run, "scenes", split), read(run, "views", split, VIEW_COLS),
                                    read(run, "candidates", split), read(run, "rollouts", split), catalog, params, rng)  # fmt: skip
    return out


def sizes_table(built: dict[str, DS.BuiltSplit]) -> pd.DataFrame:
    """Per class, the object's width (smaller side of its mask's box) and extent (larger side) in input pixels
    over every view of both splits: median and 10-90 %."""
    rows = []
    for b in built.values():
        v = b.views
        s = int(v["image_size"].iloc[0])
        ims = np.stack([np.frombuffer(x, np.uint8).reshape(s, s, 3) for x in v["image"]])
        w, e = INP.object_extent(ims)
        rows.append(pd.DataFrame({"class_name": v["class_name"].to_numpy(), "width": w, "extent": e}))
    df = pd.concat(rows, ignore_index=True)
    q = lambda x, p: float(np.percentile(x, p))  # noqa: E731
    out = []
    for c, g in [*df.groupby("class_name"), ("all", df)]:
        out.append({"class": c, "views": len(g),
                    **{f"{k}_{n}": q(g[k], p) for k in ("width", "extent") for n, p in (("p10", 10), ("med", 50), ("p90", 90))}})  # fmt: skip
    return pd.DataFrame(out)


def data_of(b: DS.BuiltSplit, part: str | None) -> DS.GraspData:
    g = b.grasps if part is None else b.grasps[b.grasps["part"] == part].reset_index(drop=True)
    used = pd.MultiIndex.from_frame(g[["scene_id", "view"]])
    v = b.views[pd.MultiIndex.from_frame(b.views[["scene_id", "view"]]).isin(used)].reset_index(drop=True)
    return DS.grasp_data(g, v)


def views_data(b: DS.BuiltSplit, part: str) -> DS.GraspData:
    g = b.grasps[b.grasps["part"] == part].reset_index(drop=True)
    v = b.views[b.views["scene_id"].isin(set(g["scene_id"]))].reset_index(drop=True)
    return DS.grasp_data(g, v)


def ranking(rows: pd.DataFrame, p: np.ndarray) -> dict:
    pred = pd.DataFrame({"scene_id": rows["scene_id"], "candidate_id": rows["candidate_id"], "p_success": p})
    d = D.diagnostics(rows, {"m": D.scores(rows, {"m": pred})["m"]}, n_boot=10, ks=(1,)).iloc[0]
    return {"auc": float(d["auc"]), "top1": float(d["top1"])}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path)
    ap.add_argument("--config", type=Path, default=Path(__file__).resolve().parents[1] / "config.yaml")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--first-seed", type=int, default=0, help="seed indices first-seed .. first-seed + seeds - 1")
    ap.add_argument("--models", nargs="+", default=["em1", "em2"])
    ap.add_argument("--size-m", type=float, default=0.18)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--csv", type=Path, default=None)
    ap.add_argument("--measure-only", action="store_true")
    a = ap.parse_args(argv)
    torch.set_num_threads(a.threads)
    config = validate_config(yaml.safe_load(a.config.read_text()))
    cam = config["sim"]["camera"]
    arms = {"centre": {"mode": "centre"},
            "object": {"mode": "object", "size_m": a.size_m, "render_crop": cam["crop"], "depth_range": cam["depth_range"]}}  # fmt: skip
    t0 = time.monotonic()
    built = {arm: build(a.run, config, crop) for arm, crop in arms.items()}
    print(f"built both datasets in {time.monotonic() - t0:.0f} s", flush=True)
    pd.set_option("display.width", 200)
    for arm, b in built.items():
        print(f"\nobject size in the {config['evaluative']['image_size']} px input, crop {arm}")
        print(sizes_table(b).to_string(index=False, float_format="%.0f"), flush=True)
    for split in ("train", "test"):  # same grasps, parts, labels, weights in both arms
        x, y = (built[arm][split].grasps.drop(columns=["grasp"]) for arm in arms)
        pd.testing.assert_frame_equal(x, y)
    if a.measure_only:
        return 0
    p = dict(config["evaluative"], threads=a.threads)
    base = int(config["seed"])
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        backbones = {}
        for arm, b in built.items():
            data = {"train": data_of(b["train"], "train"), "val": data_of(b["train"], "val"),
                    "test": data_of(b["test"], None)}  # fmt: skip
            for model in a.models:
                t1 = time.monotonic()
                pre = p["pretrain"]
                rng = rng_for(base, "pretrain_backbone", model)
                tr = DS.views_only(views_data(b["train"], "train"), pre["max_views"], rng)
                va = DS.views_only(views_data(b["train"], "val"), pre["max_views"], rng)
                cfg = TRN.TrainConfig(epochs=pre["epochs"], batch_size=pre["batch_size"], lr=pre["lr"], patience=0,
                                      seed=derive_seed(base, "pretrain_backbone", model), threads=a.threads)  # fmt: skip
                state, _ = PRE.pretrain_backbone(
                    model, p["width"], p["image_size"], tr, va, cfg, n_classes=len(CLASSES)
                )
                backbones[arm, model] = str(MF.save_state(Path(tmp) / f"{arm}-{model}-bb.pt", state, {}))
                print(f"pretrained {model} on crop {arm} in {time.monotonic() - t1:.0f} s", flush=True)
                for k in range(a.first_seed, a.first_seed + a.seeds):
                    seed = derive_seed(base, "train", model) if k == 0 else derive_seed(base, "train", model, "ab", k)
                    t1 = time.monotonic()
                    spec = EV.ModelSpec(name=model, width=p["width"], image_size=p["image_size"], init=p["init"])
                    net = EV.build_model(spec, backbone=backbones[arm, model], seed=seed)
                    tc = TRN.TrainConfig(epochs=p["epochs"], batch_size=p["batch_size"], lr=p["lr"],
                                         weight_decay=p["weight_decay"], patience=p["patience"], seed=seed,
                                         threads=a.threads, standardise_grasp=p["standardise_grasp"],
                                         select_on=p["select_on"])  # fmt: skip
                    _, log = TRN.train(net, data["train"], data["val"], tc)
                    r = {"model": model, "arm": arm, "seed_index": k, "seed": seed, "epochs": len(log)}
                    for part in ("val", "test"):
                        s = ranking(data[part].rows, TRN.predict(net, data[part]))
                        r |= {f"{part}_auc": s["auc"], f"{part}_top1": s["top1"]}
                    r["seconds"] = time.monotonic() - t1
                    rows.append(r)
                    print(" ".join(f"{k}={v:.4f}" if isinstance(v, float) else f"{k}={v}" for k, v in r.items()),
                          flush=True)  # fmt: skip
                    if a.csv:
                        pd.DataFrame(rows).to_csv(a.csv, index=False)
    print_tables(pd.DataFrame(rows))
    return 0


def print_tables(df: pd.DataFrame) -> None:
    metrics = ["val_auc", "val_top1", "test_auc", "test_top1"]
    g = df.groupby(["model", "arm"])[metrics]
    print("\nper arm: mean (sample std over seeds)")
    print((g.mean().round(4).astype(str) + " (" + g.std(ddof=1).round(4).astype(str) + ")").to_string())
    w = df.pivot_table(index=["model", "seed_index"], columns="arm", values=metrics)
    diff = pd.DataFrame({m: w[(m, "object")] - w[(m, "centre")] for m in metrics})
    print("\npaired differences, object - centre (per seed; then mean, std, t-interval half-width)")
    print(diff.round(4).to_string())
    dg = diff.groupby(level="model")
    n = dg.size().to_numpy()[:, None]
    from scipy import stats

    half = stats.t.ppf(0.975, np.maximum(n - 1, 1)) * dg.std(ddof=1) / np.sqrt(n)
    print((dg.mean().round(4).astype(str) + " +- " + half.round(4).astype(str)).to_string())


if __name__ == "__main__":
    raise SystemExit(main())
