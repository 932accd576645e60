"""Backbone pretraining, the `pretrain` initialisation of EM1/EM2 (thesis 5.3.1, 5.3.2).

The backbone (VGG-16 for EM1, ResNet-50 for EM2, at the network's width) learns to tell each view's object class
(`GraspData.view_class`) in a `BackboneClassifier`; its weights then load into EM1/EM2 of the same width
(`build_model(spec, backbone=...)`), which freezes them.  The epoch loop, its checkpoints and its determinism are
the evaluative training's (`pipeline.grasping.evaluative.training.fit`).
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable

import numpy as np
import pandas as pd
import torch
import torch.nn.functional as F

from pipeline.grasping.evaluative.dataset import GraspData
from pipeline.grasping.evaluative.networks import ARCH, BackboneClassifier
from pipeline.grasping.evaluative.preprocessing import preprocess, select_device
from pipeline.grasping.evaluative.training import LOG, TrainConfig, fit, setup_run

PRETRAIN_COLUMNS = ["epoch", "train_loss", "train_acc", "val_loss", "val_acc", "images_per_s", "seconds", "device"]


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
) -> tuple[dict[str, torch.Tensor], pd.DataFrame]:
    """Train a `BackboneClassifier` to predict each view's object class (`view_class`); returns its backbone.

    `arch` is "vgg16"/"resnet50" (or "em1"/"em2"). The returned state dict has torchvision's backbone names and
    loads into EM1/EM2 of the same width with `build_model(spec, backbone=...)`, which then freezes it.
    """
    logger = logger or LOG
    arch = ARCH.get(arch, arch)
    device = select_device()
    setup_run(config, device)
    classes = np.asarray(train_data.view_class, dtype=np.int64)
    n_classes = int(n_classes or (int(classes.max()) + 1 if len(classes) else 1))
    torch.manual_seed(config.seed)
    model = BackboneClassifier(arch, width, n_classes).to(device)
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
        logits = model(preprocess(images[np.sort(idx)], image_size, device))
        target = y[torch.as_tensor(np.sort(idx), device=device)]
        loss = F.cross_entropy(logits, target, reduction="sum")
        (loss / len(idx)).backward()
        return float(loss.detach()), float((logits.argmax(1) == target).sum()), float(len(idx))

    @torch.no_grad()
    def evaluate() -> dict:
        model.eval()
        yv = torch.as_tensor(np.asarray(val_data.view_class, dtype=np.int64), device=device)
        logits = torch.cat(
            [
                model(preprocess(val_data.images[i : i + config.stem_batch], image_size, device))
                for i in range(0, len(val_data.images), config.stem_batch)
            ]
        )
        model.train()
        return {
            "val_loss": float(F.cross_entropy(logits, yv)),
            "val_acc": float((logits.argmax(1) == yv).float().mean()),
        }

    meta = {"arch": arch, "width": width, "image_size": image_size, "n_classes": n_classes, "n_views": len(images)}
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
    return model.backbone_state_dict(), metrics
