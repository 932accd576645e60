"""EM-L, the grasp-centred evaluator (beyond the thesis; in the spirit of Dex-Net 2.0's GQ-CNN, Mahler et al. 2017):
f(patch, h) -> P(success), where the patch is the colourised view around the image of the grasp's contact centre,
rotated to its approach and of a fixed metric size (`patches.py`), and h the standardised 280-number grasp vector.

EM-L reuses EM1/EM2's training, prediction and model files unchanged: `patch_data` turns a `GraspData` into one
whose "views" are the grasps' patches (view i is grasp i's), so the epoch loop's per-view image pathway runs once
per grasp. Its image pathway is a small GQ-CNN-like stack, random init (`scratch`: nothing frozen, no backbone):
3 x (convolution, ReLU, 2 x 2 max-pool) -> FC; the grasp vector -> FC; added, as EM1 adds them; FC; FC-2.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from pipeline.grasping.evaluative.dataset import GRASP_DIM, GraspData
from pipeline.grasping.evaluative.networks import EvaluativeNet, ModelSpec

CHANNELS = (16, 32, 64)  # per convolution block (not scaled by `width`: the network is small already)
HIDDEN = 128  # FC width


def build_eml(spec: ModelSpec, seed: int | None = 0) -> EML:
    """A fresh EM-L for `spec` (init scratch), seeded when `seed` is not None (as networks.build_model)."""
    if seed is not None:
        torch.manual_seed(seed)
    return EML(spec)


def patch_data(data: GraspData) -> GraspData:
    """EM-L's view of a split: images = the grasps' patches, view_index = 0..N-1 (each grasp its own view)."""
    n = len(data)
    if data.patches is None and n:
        raise ValueError("EM-L needs the grasps' patches: build the dataset with evaluative.patch")
    return GraspData(
        images=data.patches if data.patches is not None else np.zeros((0, 1, 1, 3), np.uint8),  # no grasps: none
        view_class=data.view_class[data.view_index] if n else np.zeros(0, np.int64),
        view_index=np.arange(n, dtype=np.int64),
        grasp=data.grasp,
        label=data.label,
        weight=data.weight,
        rows=data.rows,
    )


class EML(EvaluativeNet):
    """Patch CNN + FC (image), FC (grasp), add, FC, FC-2; everything trained (init scratch)."""

    backbone_prefixes = ()
    ignored_prefixes = ()

    def __init__(self, spec: ModelSpec) -> None:
        super().__init__()
        if spec.init != "scratch":
            raise ValueError(f"EM-L is trained from random weights (init scratch), got {spec.init!r}")
        self.spec = spec
        layers: list[nn.Module] = []
        c_in = 3
        for i, c in enumerate(CHANNELS):
            k = 5 if i == 0 else 3
            layers += [nn.Conv2d(c_in, c, k, padding=k // 2), nn.ReLU(inplace=True), nn.MaxPool2d(2)]
            c_in = c
        self.conv = nn.Sequential(*layers)
        side = spec.image_size // 2 ** len(CHANNELS)
        self.image_fc = nn.Linear(c_in * side * side, HIDDEN)
        self.grasp_fc = nn.Linear(GRASP_DIM, HIDDEN)
        self.fc = nn.Linear(HIDDEN, HIDDEN)
        self.out = nn.Linear(HIDDEN, 2)
        self.relu = nn.ReLU()
        for m in self.modules():
            if isinstance(m, (nn.Conv2d, nn.Linear)) and m is not self.out:
                nn.init.kaiming_normal_(m.weight, mode="fan_in", nonlinearity="relu")
                nn.init.zeros_(m.bias)
        self.freeze()

    def stem_modules(self) -> list[nn.Module]:
        return []

    def stem(self, images: torch.Tensor) -> torch.Tensor:
        return images  # nothing frozen: the patches themselves

    def _head(self, features: torch.Tensor, grasp: torch.Tensor, view_index: torch.Tensor | None) -> torch.Tensor:
        img = self.relu(self.image_fc(self.conv(features).flatten(1)))
        img = img if view_index is None else img.index_select(0, view_index)
        return self.out(self.relu(self.fc(img + self.relu(self.grasp_fc(grasp)))))
