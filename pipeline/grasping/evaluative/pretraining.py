"""Backbone pretraining, the `pretrain` initialisation of EM1/EM2 (thesis 5.3.1, 5.3.2).

The backbone (VGG-16 for EM1, ResNet-50 for EM2, at the network's width) learns to tell each view's object class
(`GraspData.view_class`) in a `BackboneClassifier`; its weights then load into EM1/EM2 of the same width
(`build_model(spec, backbone=...)`), which freezes them.  The epoch loop, its checkpoints and its determinism are
the evaluative training's (`pipeline.grasping.evaluative.training.fit`).

Tasks (`evaluative.pretrain.task`): `class`, the class through global average pooling alone, which rewards
features that ignore where the object is and how it lies; `class_map`, the class and, from the backbone's whole
feature map (no pooling), the view's own colourised image averaged over MAP_SIDE x MAP_SIDE cells (`coarse_map`:
where the object is, its silhouette, depth and curvature), the squared error added to the cross-entropy. The
target needs no label beyond the image; the grasp networks after it read the frozen map where the grasp is.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable

import numpy as np
import pandas as pd
import torch
import torch.nn.functional as F
from torch import nn

from pipeline.grasping.evaluative.dataset import GraspData
from pipeline.grasping.evaluative.networks import ARCH, BackboneClassifier
from pipeline.grasping.evaluative.preprocessing import preprocess, select_device
from pipeline.grasping.evaluative.training import LOG, TrainConfig, fit, setup_run

PRETRAIN_COLUMNS = ["epoch", "train_loss", "train_acc", "val_loss", "val_acc", "images_per_s", "seconds", "device"]
#: `evaluative.pretrain.task` (the schema's enum)
PRETRAIN_TASKS = ("class", "class_map")
#: side of `coarse_map`'s grid: 8 x 8 cells of 8 px at the default 64 px input, about an object's width
MAP_SIDE = 8


def coarse_map(images: torch.Tensor, side: int = MAP_SIDE) -> torch.Tensor:
    """(U, 3, s, s) network inputs -> (U, 3 side^2): each channel (depth, mean and Gaussian curvature) averaged
    over side x side cells: where the object lies in the view and its coarse shape, the `class_map` target."""
    return F.adaptive_avg_pool2d(images, side).flatten(1)


class MapPretrainer(nn.Module):
    """A `BackboneClassifier` (`net`, whose backbone is what is kept) and a linear read-out of its whole feature
    map to `coarse_map` (`map`): the map has to stay in the features, so they keep position and shape."""

    def __init__(self, arch: str, width: float, n_classes: int, image_size: int, side: int = MAP_SIDE) -> None:
        super().__init__()
        self.net = BackboneClassifier(arch, width, n_classes)  # first: its weights draw as class-only's do
        self.net.eval()
        with torch.no_grad():
            features = self.net.backbone(torch.zeros(1, 3, image_size, image_size)).numel()
        self.net.train()
        self.map = nn.Linear(features, 3 * side * side)

    def forward(self, images: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        f = self.net.backbone(images)
        head = self.net.classifier if self.net.arch == "vgg16" else self.net.fc
        return head(self.net.pool(f).flatten(1)), self.map(f.flatten(1))


def pretrain_backbone(
    arch: str,
    width: float,
    image_size: int,
    train_data: GraspData,
    val_data: GraspData | None = None,
    config: TrainConfig = TrainConfig(),
    n_classes: int | None = None,
    checkpoint: str | os.PathLike | None = None,
    logger: logging.Logger | None = None,
    callback: Callable[[dict], None] | None = None,
    task: str = "class",
) -> tuple[dict[str, torch.Tensor], pd.DataFrame]:
    """Train a `BackboneClassifier` to predict each view's object class (`view_class`), and with task `class_map`
    also its `coarse_map`; returns its backbone.

    `arch` is "vgg16"/"resnet50" (or "em1"/"em2"). The returned state dict has torchvision's backbone names and
    loads into EM1/EM2 of the same width with `build_model(spec, backbone=...)`, which then freezes it.
    """
    if task not in PRETRAIN_TASKS:
        raise ValueError(f"pretrain_backbone: task must be one of {PRETRAIN_TASKS}, got {task!r}")
    logger = logger or LOG
    arch = ARCH.get(arch, arch)
    device = select_device()
    setup_run(config, device)
    classes = np.asarray(train_data.view_class, dtype=np.int64)
    n_classes = int(n_classes or (int(classes.max()) + 1 if len(classes) else 1))
    torch.manual_seed(config.seed)
    with_map = task == "class_map"
    model = (MapPretrainer(arch, width, n_classes, image_size) if with_map
             else BackboneClassifier(arch, width, n_classes)).to(device)  # fmt: skip

    def losses(x: torch.Tensor, target: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Summed over the views: the cross-entropy (+ each view's mean squared map error), and the logits."""
        out = model(x)
        logits = out[0] if with_map else out
        loss = F.cross_entropy(logits, target, reduction="sum")
        if with_map:
            loss = loss + F.mse_loss(out[1], coarse_map(x), reduction="none").mean(1).sum()
        return loss, logits

    y = torch.as_tensor(classes, device=device)
    images = train_data.images
    logger.info(
        "pretrain %s (width %s, %d px) on %s: %d views, %d classes",
        arch,
        width,
        image_size,
        device.type,
        len(images),
        n_classes,
    )

    def step(idx: np.ndarray) -> tuple[float, float, float]:
        target = y[torch.as_tensor(np.sort(idx), device=device)]
        loss, logits = losses(preprocess(images[np.sort(idx)], image_size, device), target)
        (loss / len(idx)).backward()
        return float(loss.detach()), float((logits.argmax(1) == target).sum()), float(len(idx))

    @torch.no_grad()
    def evaluate() -> dict:
        model.eval()
        yv = torch.as_tensor(np.asarray(val_data.view_class, dtype=np.int64), device=device)
        logits, mse = [], []
        for i in range(0, len(val_data.images), config.stem_batch):
            x = preprocess(val_data.images[i : i + config.stem_batch], image_size, device)
            out = model(x)
            if with_map:
                out, m = out
                mse.append(F.mse_loss(m, coarse_map(x), reduction="none").mean(1))
            logits.append(out)
        logits = torch.cat(logits)
        model.train()
        loss = F.cross_entropy(logits, yv) + (torch.cat(mse).mean() if with_map else 0.0)
        return {"val_loss": float(loss), "val_acc": float((logits.argmax(1) == yv).float().mean())}

    meta = {"arch": arch, "width": width, "image_size": image_size, "n_classes": n_classes, "n_views": len(images)}
    meta |= {"task": task} if with_map else {}  # class-only's checkpoint key as before
    _, metrics = fit(
        what=f"pretrain_{arch}",
        model=model,
        n_train=len(images),
        step=step,
        evaluate=evaluate if val_data is not None and len(val_data.images) else None,
        config=config,
        device=device,
        meta=meta,
        columns=PRETRAIN_COLUMNS,
        checkpoint=checkpoint,
        logger=logger,
        callback=callback,
    )
    return (model.net if with_map else model).backbone_state_dict(), metrics
