"""The evaluative networks' inputs (thesis 5.3): the device, the colourised images normalised as the ImageNet
backbones expect, and the frozen part's features computed once per view.

EM1's and EM2's frozen layers are constant, so their output is computed once per view (`stem_features`) and cached
for training; `preprocess` maps stored uint8 views to the backbones' normalised float input, resized where the
network's input side differs.
"""

from __future__ import annotations

import logging
import time

import numpy as np
import torch
import torch.nn.functional as F

from pipeline.grasping.evaluative.networks import IMAGENET_MEAN, IMAGENET_STD, EvaluativeNet


def select_device() -> torch.device:
    """CUDA when available, else CPU (recorded in the metrics)."""
    return torch.device("cuda" if torch.cuda.is_available() else "cpu")


def preprocess(images: np.ndarray | torch.Tensor, image_size: int, device: torch.device | None = None) -> torch.Tensor:
    """uint8 (U, S, S, 3) views -> float (U, 3, s, s) in [0, 1], normalised with ImageNet's per-channel mean/std.

    Resized (bilinear, antialiased) when the stored side S differs from `image_size`.
    """
    x = torch.as_tensor(np.ascontiguousarray(images) if isinstance(images, np.ndarray) else images)
    if device is not None:
        x = x.to(device)
    x = x.permute(0, 3, 1, 2).float().div_(255.0)
    if x.shape[-1] != image_size or x.shape[-2] != image_size:
        x = F.interpolate(x, size=(image_size, image_size), mode="bilinear", align_corners=False, antialias=True)
    mean = torch.tensor(IMAGENET_MEAN, device=x.device).view(1, 3, 1, 1)
    std = torch.tensor(IMAGENET_STD, device=x.device).view(1, 3, 1, 1)
    return (x - mean) / std


@torch.no_grad()
def stem_features(
    model: EvaluativeNet,
    images: np.ndarray,
    device: torch.device,
    batch: int = 64,
    logger: logging.Logger | None = None,
    store: torch.device | str | None = None,
) -> torch.Tensor:
    """The frozen part's output for every view (V, C, h, w), computed once (eval mode, no gradients) on `device`.

    Kept on `store`: by default `device`, except on CUDA when the whole cache would take more than half the free GPU
    memory, where it stays in (pinned) CPU memory and batches are moved over as they are used.
    """
    was_training = model.training
    model.eval()
    t0 = time.monotonic()
    feats: torch.Tensor | None = None
    with torch.no_grad():
        for i in range(0, len(images), batch):
            f = model.stem(preprocess(images[i : i + batch], model.spec.image_size, device))
            if feats is None:
                nbytes = len(images) * f[0].numel() * f.element_size()
                where = torch.device(store) if store is not None else device
                if store is None and device.type == "cuda" and nbytes > 0.5 * torch.cuda.mem_get_info(device)[0]:
                    where = torch.device("cpu")
                pin = where.type == "cpu" and device.type == "cuda"
                feats = torch.empty((len(images), *f.shape[1:]), dtype=f.dtype, device=where, pin_memory=pin)
            feats[i : i + len(f)] = f.to(feats.device)
    model.train(was_training)
    if feats is None:
        feats = torch.empty(0)
    if logger is not None:
        logger.info(
            "frozen features of %d views: %s, %.0f MiB on %s, %.1f s",
            len(images),
            tuple(feats.shape[1:]),
            feats.numel() * feats.element_size() / 2**20,
            feats.device.type,
            time.monotonic() - t0,
        )
    return feats
