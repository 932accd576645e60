"""Training and prediction of the evaluative networks EM1/EM2 (thesis 5.3, Eq. 5.9, 5.5): the shared epoch loop.

The evaluative package's API for the workflow scripts (this module, unless named):

    TrainConfig(epochs=20, batch_size=64, lr=1e-4, weight_decay=0.0, optimizer="adam", momentum=0.9,
                patience=5, seed=0, threads=None, stem_batch=64, standardise_grasp=False,
                select_on="scene_auc")
    train(model, train_data, val_data=None, config=TrainConfig(), checkpoint=None, logger=None, callback=None)
        -> (state_dict, metrics: DataFrame[epoch, train_loss, train_acc, val_loss, val_acc, val_recall_success,
                                           val_recall_failure, val_scene_auc, images_per_s, seconds, device])
    predict(model_or_path, data, batch_size=256, view_batch=64) -> np.ndarray float64 (N,) P(success)
    prediction_table(data, p_success) -> DataFrame[scene_id, candidate_id, p_success, label]  # PREDICTION_SCHEMA
    pretrain_backbone(arch, width, image_size, train_data, val_data=None, config=TrainConfig(), n_classes=None,
                      checkpoint=None, logger=None, callback=None)                 # .pretraining
        -> (backbone_state_dict, metrics: DataFrame[epoch, train_loss, train_acc, val_loss, val_acc,
                                                    images_per_s, seconds, device])
    save_state(path, state_dict, meta) -> Path          # .model_files; atomic; meta is JSON-able (spec, config, ...)
    load_state(path) -> (state_dict, meta)              # .model_files; checked, then torch.load(weights_only=True)
    save_model(model, path, **meta) -> Path             # .model_files; save_state with meta["spec"] = model.spec
    load_model(path, device=None) -> EvaluativeNet      # .model_files; rebuilt from the file alone (eval mode)
    preprocess(images_uint8, image_size, device=None) -> Tensor   # .preprocessing; (U,S,S,3) uint8 -> (U,3,s,s)
    stem_features(model, images_uint8, device, batch=64, logger=None, store=None) -> Tensor  # .preprocessing
    select_device() -> torch.device                     # .preprocessing; CUDA when available, else CPU
    ModelSpec(name="em1", width=1.0, image_size=224, init="pretrain")       # .networks
    build_model(spec, backbone=None, seed=0) -> EvaluativeNet                  # .networks
    load_backbone_state_dict(model, path_or_dict) -> None                      # .networks
    network(spec) -> EvaluativeNet                      # .networks: random weights, no loading
    BackboneClassifier(arch, width, n_classes)          # .networks: the pretrain network
    synthetic_grasp_data(n_views=32, grasps_per_view=8, size=64, seed=0, n_classes=2)  # tests/helpers/grasp_data.py

Training (Eq. 5.9): the two-way softmax cross-entropy, each grasp weighted by `GraspData.weight`, averaged over the
weights of a batch. The frozen layers (EM1: conv1_1-conv4_3 with pool1-4; EM2: conv1-conv4_x) are constant, so
their output is computed once per view before the first epoch and cached (the thesis froze them "to speed up
training"; the cache is the consequence); only the trainable part runs per batch, and the image pathway after the
cache runs once per distinct view in the batch. With init `scratch` nothing is frozen or cached.

Every epoch ends with a checkpoint (model, optimiser, epoch, RNG state, metrics so far, best weights) written
atomically; `train` resumes from it when it exists (an interrupted Snakemake job rerun with --rerun-incomplete
continues), and may be resumed with more epochs. The epoch's grasp order derives from (seed, epoch), so a resumed
run gives the same weights as an uninterrupted one. The checkpoint kept (and early stopping, `patience` epochs
without a better value) is chosen on `select_on`: `scene_auc` (default), the validation part's mean within-scene
AUC (pipeline.core.stats.mean_scene_auc, scenes with both outcomes; what GEA's re-ranking inside a scene and top-1
depend on), or `loss`, the weighted validation loss (the loss optimised stays Eq. 5.9's balanced one either way);
with no validation scene holding both outcomes it falls back to the loss. `pretrain_backbone` selects on the loss.
CPU runs are seeded and use deterministic algorithms.
"""

from __future__ import annotations

import json
import logging
import math
import os
import time
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import torch
import torch.nn.functional as F
from torch import nn

from pipeline.core.formats import load_torch, save_torch
from pipeline.core.sealing import CorruptFileError
from pipeline.core.stats import mean_scene_auc
from pipeline.grasping.evaluative.dataset import GRASP_DIM, GraspData
from pipeline.grasping.evaluative.model_files import cpu_state, load_model
from pipeline.grasping.evaluative.networks import EvaluativeNet, grasp_statistics
from pipeline.grasping.evaluative.preprocessing import preprocess, select_device, stem_features

__all__ = [
    "METRIC_COLUMNS",
    "PREDICTION_SCHEMA",
    "TrainConfig",
    "epoch_order",
    "fit",
    "predict",
    "prediction_table",
    "setup_run",
    "train",
]

LOG = logging.getLogger("pipeline.grasping.evaluative.training")
METRIC_COLUMNS = [
    "epoch",
    "train_loss",
    "train_acc",
    "val_loss",
    "val_acc",
    "val_recall_success",
    "val_recall_failure",
    "val_scene_auc",  # mean within-scene AUC of the validation part (NaN: no scene with both outcomes)
    "images_per_s",
    "seconds",
    "device",
]
CHECKPOINT_VERSION = 1
#: TrainConfig.select_on -> (metric column, larger is better)
SELECT_ON = {"scene_auc": ("val_scene_auc", True), "loss": ("val_loss", False)}


@dataclass(frozen=True)
class TrainConfig:
    """Optimisation settings shared by `train` and `pretrain_backbone`."""

    epochs: int = 20  # the thesis trained 20 epochs (5.5)
    batch_size: int = 64
    lr: float = 1e-4
    weight_decay: float = 0.0
    optimizer: str = "adam"  # adam | sgd
    momentum: float = 0.9  # sgd only
    patience: int = 5  # epochs without a better selection metric before stopping; 0 = never stop early
    seed: int = 0
    threads: int | None = None  # torch intra-op threads (None: torch's default)
    stem_batch: int = 64  # views per forward pass when computing the frozen features
    # train only: the grasp vector standardised with the training rows' statistics (networks.grasp_statistics),
    # set on the model before the first epoch and stored in its file by save_model
    standardise_grasp: bool = False  # off: the paired A/B did not win for EM2 (docs/evaluative.md)
    select_on: str = "scene_auc"  # the kept epoch: best validation mean within-scene AUC (scene_auc) or loss (train)

    def __post_init__(self) -> None:
        if self.optimizer not in ("adam", "sgd"):
            raise ValueError(f"TrainConfig.optimizer must be adam or sgd, got {self.optimizer!r}")
        if self.select_on not in SELECT_ON:
            raise ValueError(f"TrainConfig.select_on must be one of {sorted(SELECT_ON)}, got {self.select_on!r}")
        if self.epochs < 1 or self.batch_size < 1 or self.lr <= 0 or self.patience < 0:
            raise ValueError(f"TrainConfig: invalid values {self}")

    @classmethod
    def from_dict(cls, d: Mapping) -> TrainConfig:
        """From a config slice; unknown keys are an error (they are typos)."""
        names = {f.name for f in fields(cls)}
        extra = set(d) - names
        if extra:
            raise ValueError(f"TrainConfig: unknown keys {sorted(extra)}")
        return cls(**dict(d))


# ----------------------------------------------------------------------------------------------
# Determinism
# ----------------------------------------------------------------------------------------------
def setup_run(config: TrainConfig, device: torch.device) -> None:
    """A training run's torch threads and seed; deterministic algorithms on the CPU."""
    if config.threads:
        torch.set_num_threads(int(config.threads))
    torch.manual_seed(config.seed)
    if device.type == "cpu":
        torch.use_deterministic_algorithms(True, warn_only=True)


# ----------------------------------------------------------------------------------------------
# The epoch loop shared by train and pretrain_backbone
# ----------------------------------------------------------------------------------------------
def _optimizer(params: list[nn.Parameter], config: TrainConfig) -> torch.optim.Optimizer:
    if config.optimizer == "adam":
        return torch.optim.Adam(params, lr=config.lr, weight_decay=config.weight_decay)
    return torch.optim.SGD(params, lr=config.lr, momentum=config.momentum, weight_decay=config.weight_decay)


def epoch_order(seed: int, epoch: int, n: int) -> np.ndarray:
    # from (seed, epoch) alone: a resumed run shuffles exactly as an uninterrupted one
    return np.random.default_rng([int(seed) & 0xFFFFFFFF, 0x45A1, epoch]).permutation(n)


def _resume_key(config: TrainConfig) -> dict:
    d = asdict(config)
    for k in ("epochs", "patience", "threads", "stem_batch"):  # may change between runs without changing the math
        d.pop(k)
    if not d.pop("standardise_grasp"):  # off (and pretraining): the key of the files written before the switch
        return d
    return d | {"standardise_grasp": True}


def _checkpoint_key(what: str, config: TrainConfig, meta: dict) -> dict:
    """What must agree for a checkpoint to be resumed (JSON-normalised)."""
    return json.loads(json.dumps({"what": what, "config": _resume_key(config), **meta}))


def _read_checkpoint(ckpt: Path | None, key: dict) -> dict | None:
    """The checkpoint at `ckpt` when there is one (weights_only), after checking it belongs to this run.

    A corrupted checkpoint is a lost cache, not a failure: it is moved aside (`load_torch`) and training starts
    from epoch 1."""
    if ckpt is None or not ckpt.exists():
        return None
    try:
        c = load_torch(ckpt)
    except CorruptFileError as err:
        LOG.warning("%s; training starts from the first epoch", err)
        return None
    saved = json.loads(c["key"])
    if saved != key:
        raise ValueError(f"checkpoint {ckpt} was written for another run: {saved} != {key}; delete it to restart")
    return c


def fit(
    *,
    what: str,
    model: nn.Module,
    n_train: int,
    step: Callable[[np.ndarray], tuple[float, float, float]],
    evaluate: Callable[[], dict] | None,
    config: TrainConfig,
    device: torch.device,
    meta: dict,
    columns: list[str],
    checkpoint: str | os.PathLike | None,
    logger: logging.Logger,
    callback: Callable[[dict], None] | None,
    select: tuple[str, bool] = ("val_loss", False),
) -> tuple[dict[str, torch.Tensor], pd.DataFrame]:
    # select: (the metric column the kept weights and early stopping follow, larger is better); best_val holds it
    # signed so that smaller is better, and is checkpointed with the count of epochs without improvement; an exact
    # tie (a saturated scene AUC) is broken by the lower validation loss (best_loss)
    select_col, larger = select
    params = [p for p in model.parameters() if p.requires_grad]
    opt = _optimizer(params, config)
    rows: list[dict] = []
    best_state: dict[str, torch.Tensor] | None = None
    best_val, best_loss, bad, start, done = math.inf, math.inf, 0, 1, False
    key = _checkpoint_key(what, config, meta)
    ckpt = Path(checkpoint) if checkpoint else None
    c = _read_checkpoint(ckpt, key)
    if c is not None:
        model.load_state_dict(c["model"])
        opt.load_state_dict(c["optimizer"])
        torch.set_rng_state(c["torch_rng"])
        rows = json.loads(c["metrics"])
        best_state = dict(c["best_state"]) if c.get("best_state") else None
        best_val, bad, done = float(c["best_val"]), int(c["bad_epochs"]), bool(c["done"])
        best_loss = float(c.get("best_loss", math.inf))
        start = int(c["epoch"]) + 1
        logger.info("%s: resuming from %s after epoch %d%s", what, ckpt, start - 1, " (finished)" if done else "")
    for epoch in range(start, config.epochs + 1):
        if done:
            break
        model.train()
        order = epoch_order(config.seed, epoch, n_train)
        t0 = time.monotonic()
        loss_sum = correct = wsum = 0.0
        n_seen = 0
        for i in range(0, n_train, config.batch_size):
            idx = order[i : i + config.batch_size]
            opt.zero_grad(set_to_none=True)
            ls, cs, ws = step(idx)
            opt.step()
            loss_sum, correct, wsum, n_seen = loss_sum + ls, correct + cs, wsum + ws, n_seen + len(idx)
        seconds = time.monotonic() - t0
        row = {
            "epoch": epoch,
            "train_loss": loss_sum / max(wsum, 1e-12),
            "train_acc": correct / max(n_seen, 1),
            "images_per_s": n_seen / max(seconds, 1e-9),
            "seconds": seconds,
            "device": device.type,
        }
        val = evaluate() if evaluate is not None else {}
        for c in columns:
            if c not in row:
                row[c] = float(val.get(c, math.nan))
        rows.append(row)
        v = -row[select_col] if larger else row[select_col]
        if evaluate is None or v < best_val or (v == best_val and row["val_loss"] < best_loss):
            best_val, best_loss = (v, row["val_loss"]) if evaluate is not None else (math.inf, math.inf)
            bad = 0
            best_state = cpu_state(model.state_dict())
        else:
            bad += 1
        if config.patience and evaluate is not None and bad >= config.patience:
            done = True
        logger.info(
            "%s epoch %d/%d: train loss %.4f acc %.3f | val loss %.4f acc %.3f %s | %.1f img/s, %.1f s%s",
            what,
            epoch,
            config.epochs,
            row["train_loss"],
            row["train_acc"],
            row["val_loss"],
            row["val_acc"],
            f"scene AUC {row['val_scene_auc']:.3f}" if "val_scene_auc" in row else "",
            row["images_per_s"],
            seconds,
            " | early stop" if done else "",
        )
        if ckpt is not None:
            save_torch(  # atomic and sealed, as the model files
                ckpt,
                {
                    "version": CHECKPOINT_VERSION,
                    "key": json.dumps(key),
                    "model": cpu_state(model.state_dict()),
                    "optimizer": opt.state_dict(),
                    "epoch": epoch,
                    "torch_rng": torch.get_rng_state(),
                    "metrics": json.dumps(rows),
                    "best_state": best_state or {},
                    "best_val": best_val,
                    "best_loss": best_loss,
                    "bad_epochs": bad,
                    "done": done,
                },
            )
        if callback is not None:
            callback(row)
    if best_state is None:
        best_state = cpu_state(model.state_dict())
    model.load_state_dict(best_state)
    df = pd.DataFrame(rows, columns=columns)
    df["epoch"] = df["epoch"].astype("int64")
    return best_state, df


def _weighted_ce(logits: torch.Tensor, target: torch.Tensor, weight: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Eq. 5.9 per batch: sum_i w_i CE_i and sum_i w_i (the mean is their ratio)."""
    ce = F.cross_entropy(logits, target, reduction="none")
    return (ce * weight).sum(), weight.sum()


# ----------------------------------------------------------------------------------------------
# EM1 / EM2 training and prediction
# ----------------------------------------------------------------------------------------------
def _grasp_tensors(data: GraspData, device: torch.device) -> tuple[torch.Tensor, ...]:
    return (
        torch.as_tensor(data.grasp, dtype=torch.float32, device=device),
        torch.as_tensor(data.label, dtype=torch.int64, device=device),
        torch.as_tensor(data.weight, dtype=torch.float32, device=device),
        torch.as_tensor(data.view_index, dtype=torch.int64, device=device),
    )


@torch.no_grad()
def _logits(
    model: EvaluativeNet,
    data: GraspData,
    device: torch.device,
    batch_size: int = 256,
    view_batch: int = 64,
    cache: torch.Tensor | None = None,
) -> torch.Tensor:
    """Logits (N, 2) for every grasp: the stem once per view (or `cache`), the head per grasp batch."""
    was_training = model.training
    model.eval()
    out = torch.empty((len(data), 2), dtype=torch.float32, device=device)
    vi = np.asarray(data.view_index)
    by_view = np.argsort(vi, kind="stable")
    bounds = np.searchsorted(vi[by_view], np.arange(0, len(data.images) + view_batch, view_batch))
    grasp = torch.as_tensor(data.grasp, dtype=torch.float32)
    for c, v0 in enumerate(range(0, len(data.images), view_batch)):
        lo, hi = bounds[c], bounds[c + 1]
        if lo == hi:
            continue
        if cache is not None:
            feats = cache[v0 : v0 + view_batch].to(device)
        else:
            feats = model.stem(preprocess(data.images[v0 : v0 + view_batch], model.spec.image_size, device))
        idx_all = by_view[lo:hi]
        for j in range(0, len(idx_all), batch_size):
            idx = idx_all[j : j + batch_size]
            inv = torch.as_tensor(vi[idx] - v0, device=device)
            it = torch.as_tensor(idx, device=device)
            out[it] = model.head(feats, grasp[idx].to(device), inv)
    model.train(was_training)
    return out


def _binary_metrics(logits: torch.Tensor, data: GraspData) -> dict:
    label = torch.as_tensor(data.label, dtype=torch.int64, device=logits.device)
    weight = torch.as_tensor(data.weight, dtype=torch.float32, device=logits.device)
    ls, ws = _weighted_ce(logits, label, weight)
    pred = logits.argmax(1)
    pos, neg = label == 1, label == 0
    return {
        "val_loss": float(ls / ws.clamp_min(1e-12)),
        "val_acc": float((pred == label).float().mean()),
        "val_recall_success": float((pred[pos] == 1).float().mean()) if pos.any() else math.nan,
        "val_recall_failure": float((pred[neg] == 0).float().mean()) if neg.any() else math.nan,
    }


def train(
    model: EvaluativeNet,
    train_data: GraspData,
    val_data: GraspData | None = None,
    config: TrainConfig = TrainConfig(),
    checkpoint: str | os.PathLike | None = None,
    logger: logging.Logger | None = None,
    callback: Callable[[dict], None] | None = None,
) -> tuple[dict[str, torch.Tensor], pd.DataFrame]:
    """Train EM1/EM2 with the weighted cross-entropy of Eq. 5.9; returns (best state dict, per-epoch metrics).

    The model ends holding the returned weights: the epoch with the best validation metric `config.select_on`. `checkpoint` (a path) is written every
    epoch and resumed from when present. `callback(row)` runs after each epoch's checkpoint.
    """
    logger = logger or LOG
    device = select_device()
    setup_run(config, device)
    model.to(device)
    spec = model.spec
    if config.standardise_grasp:  # the training rows only (not validation): stored with the model (save_model)
        model.set_grasp_scaling(*grasp_statistics(train_data.grasp))
    else:
        model.set_grasp_scaling(np.zeros(GRASP_DIM), np.ones(GRASP_DIM))
    grasp, label, weight, view_index = _grasp_tensors(train_data, device)
    vi_np = np.asarray(train_data.view_index)
    logger.info(
        "train %s (width %s, %d px, init %s) on %s: %d grasps in %d views, %d val grasps, %d trainable parameters",
        spec.name,
        spec.width,
        spec.image_size,
        spec.init,
        device.type,
        len(train_data),
        len(train_data.images),
        len(val_data) if val_data is not None else 0,
        sum(p.numel() for p in model.parameters() if p.requires_grad),
    )
    meta = {"spec": spec.to_dict(), "n_train": len(train_data), "n_val": len(val_data) if val_data is not None else 0}
    resumed = _read_checkpoint(Path(checkpoint) if checkpoint else None, _checkpoint_key(spec.name, config, meta))
    if resumed is not None:  # the frozen features are those of the checkpoint's weights
        model.load_state_dict(resumed["model"])
    del resumed
    cache = stem_features(model, train_data.images, device, config.stem_batch, logger) if spec.frozen else None
    val_cache = (
        stem_features(model, val_data.images, device, config.stem_batch, logger)
        if spec.frozen and val_data is not None
        else None
    )

    def step(idx: np.ndarray) -> tuple[float, float, float]:
        uniq, inv = np.unique(vi_np[idx], return_inverse=True)
        if cache is not None:
            feats = cache[torch.as_tensor(uniq, device=cache.device)].to(device, non_blocking=True)
        else:
            feats = model.stem(preprocess(train_data.images[uniq], spec.image_size, device))
        it = torch.as_tensor(idx, device=device)
        logits = model.head(feats, grasp[it], torch.as_tensor(inv, device=device))
        ls, ws = _weighted_ce(logits, label[it], weight[it])
        (ls / ws.clamp_min(1e-12)).backward()
        correct = (logits.argmax(1) == label[it]).sum()
        return float(ls.detach()), float(correct), float(ws)

    def evaluate() -> dict:
        logits = _logits(model, val_data, device, 256, config.stem_batch, val_cache)
        p = torch.softmax(logits.double(), 1)[:, 1].cpu().numpy()
        auc = mean_scene_auc(val_data.rows["scene_id"].to_numpy(), val_data.label, p)
        return _binary_metrics(logits, val_data) | {"val_scene_auc": auc}

    select = SELECT_ON[config.select_on]
    if val_data is not None and len(val_data) and config.select_on == "scene_auc":
        two = pd.Series(val_data.label).groupby(val_data.rows["scene_id"].to_numpy()).nunique()
        if not (two == 2).any():
            logger.warning("no validation scene holds both outcomes: the checkpoint is chosen on the loss")
            select = SELECT_ON["loss"]

    return fit(
        what=spec.name,
        model=model,
        n_train=len(train_data),
        step=step,
        evaluate=evaluate if val_data is not None and len(val_data) else None,
        config=config,
        device=device,
        meta=meta,
        columns=METRIC_COLUMNS,
        checkpoint=checkpoint,
        logger=logger,
        callback=callback,
        select=select,
    )


def predict(
    model: EvaluativeNet | str | os.PathLike, data: GraspData, batch_size: int = 256, view_batch: int = 64
) -> np.ndarray:
    """P(success) per grasp (softmax of the two logits), images through the stem once per view."""
    if not isinstance(model, nn.Module):
        model = load_model(model, select_device())
    device = next(model.parameters()).device
    logits = _logits(model, data, device, batch_size, view_batch)
    return torch.softmax(logits.double(), 1)[:, 1].cpu().numpy()


#: the validation predictions train[model] writes (predictions/{model}/val.parquet)
PREDICTION_SCHEMA = pa.schema(
    [("scene_id", pa.string()), ("candidate_id", pa.int32()), ("p_success", pa.float64()), ("label", pa.int64())]
)


def prediction_table(data: GraspData, p_success: np.ndarray) -> pd.DataFrame:
    """One row per grasp of `data`, in its order: scene_id, candidate_id, p_success, label (PREDICTION_SCHEMA)."""
    if len(p_success) != len(data):
        raise ValueError(f"prediction_table: {len(p_success)} predictions for {len(data)} grasps")
    return pd.DataFrame({"scene_id": data.rows["scene_id"].to_numpy(), "candidate_id": data.rows["candidate_id"].to_numpy(),
                         "p_success": np.asarray(p_success, float), "label": np.asarray(data.label, np.int64)})  # fmt: skip
