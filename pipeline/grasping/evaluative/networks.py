"""The evaluative networks EM1 and EM2 of thesis 5.3 (Figures 5.5-5.6): f(I, h) -> P(success).

Both networks take a colourised view I (depth, mean curvature, Gaussian curvature; 5.3, Figure 5.4) and a grasp
vector h of 280 numbers (10 waypoints x 27 in the view's camera frame, then the 10-way one-hot grasp type) and
output two logits (failure, success); the softmax is applied by the loss (Eq. 5.9) and by prediction. "All FC
layers have RELU activation functions, except for the output layer" (5.3), so every FC layer below but the output
is followed by a ReLU.

EM1 (5.3.1, Figure 5.5)
    VGG-16's convolutional part (`features`, torchvision's indices 0-30) -> flatten -> FC-1024; the grasp vector ->
    FC-1024; element-wise addition; 4 x FC-1024; FC-2. Freezing: the thesis says "only the last three
    convolutional layers are trained, and the first 13 layers remain frozen". VGG-16 has 13 convolutional layers
    in all, so "the first 13 layers" cannot be 13 convolutions with 3 more trained; we read it as the first 13
    *layers* counting the max-pools: conv1_1 ... conv4_3 (10 convolutions) and pool1-pool3 (3 pools) frozen, and
    conv5_1, conv5_2, conv5_3 (the last three convolutional layers) trained. pool4, which has no parameters,
    sits between the two and goes with the frozen part, so the cached per-view feature is the pool4 output
    (torchvision `features[:24]`; 14 x 14 x 512 at 224).
EM2 (5.3.2, Figure 5.6)
    ResNet-50 conv1 ... conv4_x (torchvision `conv1`, `bn1`, `layer1`-`layer3`) as frozen visual features
    (14 x 14 x 1024 at 224); the grasp vector -> FC-1024, tiled to the conv4 map and added to it; conv5_x
    (torchvision `layer4`, 3 bottlenecks = 9 convolutions, randomly initialised as in the thesis); global average
    pooling; 2 x FC-64; FC-2.

`width` scales every channel count and FC width (1.0 is the thesis's network); `image_size` is the input side
(224 in the thesis). Module and parameter names follow torchvision's `vgg16` / `resnet50` so a torchvision state
dict loads into the backbone (`load_backbone_state_dict`); torchvision itself is not needed.

Initialisations (`init`): `imagenet` (a torchvision-layout state dict the user supplies, frozen as in the
thesis), `pretrain` (the backbone of a `BackboneClassifier` trained on the pipeline's own views to predict the
object class, then frozen the same way; the default) and `scratch` (random weights, nothing frozen).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import asdict, dataclass

import numpy as np
import torch
from torch import nn

from pipeline.grasping.evaluative.dataset import GRASP_DIM, NTYPES

NAMES = ("em1", "em2", "eml")  # eml: the grasp-centred evaluator, local_net.py
INITS = ("imagenet", "pretrain", "scratch")
ARCH = {"em1": "vgg16", "em2": "resnet50"}
IMAGENET_MEAN = (0.485, 0.456, 0.406)  # fixed input normalisation: torchvision's ImageNet statistics
IMAGENET_STD = (0.229, 0.224, 0.225)

VGG16_CFG = (64, 64, "M", 128, 128, "M", 256, 256, 256, "M", 512, 512, 512, "M", 512, 512, 512, "M")
VGG16_FROZEN = 24  # features[:24] = conv1_1 ... conv4_3 with pool1-pool4 (see the module docstring)
RESNET50_LAYERS = (3, 4, 6, 3)  # bottlenecks in conv2_x ... conv5_x
GRASP_CONTINUOUS = GRASP_DIM - NTYPES  # the 270 waypoint numbers; the one-hot type after them is never scaled
MIN_STD = 1e-6  # a feature with a smaller training-set spread (constant) is centred only (std taken as 1)


def grasp_statistics(grasp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-feature (mean, std) of grasp vectors (N, 280) for `EvaluativeNet.set_grasp_scaling`: the 270 waypoint
    numbers' mean and population std over the rows (std < MIN_STD, a constant feature, taken as 1); the 10
    one-hot grasp-type entries get mean 0, std 1 (left as they are: already 0/1, and dividing a rare type's
    indicator by its small std would make it the largest input). No rows: identity (zeros, ones)."""
    g = np.asarray(grasp, np.float64)
    if g.ndim != 2 or g.shape[1] != GRASP_DIM:
        raise ValueError(f"grasp_statistics: grasp vectors must be (N, {GRASP_DIM}), got {g.shape}")
    mean, std = np.zeros(GRASP_DIM), np.ones(GRASP_DIM)
    if len(g):
        mean[:GRASP_CONTINUOUS] = g[:, :GRASP_CONTINUOUS].mean(0)
        sd = g[:, :GRASP_CONTINUOUS].std(0)
        std[:GRASP_CONTINUOUS] = np.where(sd < MIN_STD, 1.0, sd)
    return mean.astype(np.float32), std.astype(np.float32)


def scaled(channels: int, width: float) -> int:
    """A channel count or FC width times the width multiplier (at least 1)."""
    return max(1, int(round(channels * width)))


@dataclass(frozen=True)
class ModelSpec:
    """What rebuilds a network: stored beside its weights (`model_files.save_state`)."""

    name: str = "em1"  # em1 | em2
    width: float = 1.0
    image_size: int = 224
    init: str = "pretrain"  # imagenet | pretrain | scratch

    def __post_init__(self) -> None:
        if self.name not in NAMES:
            raise ValueError(f"ModelSpec.name must be one of {NAMES}, got {self.name!r}")
        if self.init not in INITS:
            raise ValueError(f"ModelSpec.init must be one of {INITS}, got {self.init!r}")
        if not self.width > 0 or self.image_size < 32:
            raise ValueError(f"ModelSpec: width > 0 and image_size >= 32 needed, got {self.width}, {self.image_size}")

    @property
    def frozen(self) -> bool:
        """Whether the backbone's early layers are frozen (all inits but `scratch`)."""
        return self.init != "scratch"

    def to_dict(self) -> dict:
        return asdict(self)


# ----------------------------------------------------------------------------------------------
# Backbones in torchvision's layout
# ----------------------------------------------------------------------------------------------
def vgg16_features(width: float = 1.0) -> nn.Sequential:
    """VGG-16's convolutional part with torchvision's module indices (`features.0` = conv1_1, ...)."""
    layers: list[nn.Module] = []
    c_in = 3
    for v in VGG16_CFG:
        if v == "M":
            layers.append(nn.MaxPool2d(kernel_size=2, stride=2))
        else:
            c = scaled(int(v), width)
            layers += [nn.Conv2d(c_in, c, kernel_size=3, padding=1), nn.ReLU(inplace=True)]
            c_in = c
    return nn.Sequential(*layers)


class Bottleneck(nn.Module):
    """torchvision's ResNet v1.5 bottleneck (stride in the 3x3 convolution), same parameter names."""

    expansion = 4

    def __init__(self, c_in: int, planes: int, stride: int = 1, downsample: nn.Module | None = None) -> None:
        super().__init__()
        c_out = planes * self.expansion
        self.conv1 = nn.Conv2d(c_in, planes, 1, bias=False)
        self.bn1 = nn.BatchNorm2d(planes)
        self.conv2 = nn.Conv2d(planes, planes, 3, stride=stride, padding=1, bias=False)
        self.bn2 = nn.BatchNorm2d(planes)
        self.conv3 = nn.Conv2d(planes, c_out, 1, bias=False)
        self.bn3 = nn.BatchNorm2d(c_out)
        self.relu = nn.ReLU(inplace=True)
        self.downsample = downsample

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        identity = x if self.downsample is None else self.downsample(x)
        out = self.relu(self.bn1(self.conv1(x)))
        out = self.relu(self.bn2(self.conv2(out)))
        out = self.bn3(self.conv3(out))
        return self.relu(out + identity)


def resnet_layer(c_in: int, planes: int, blocks: int, stride: int) -> tuple[nn.Sequential, int]:
    """One ResNet stage (torchvision `layerK`); returns it and its output channels."""
    c_out = planes * Bottleneck.expansion
    downsample = None
    if stride != 1 or c_in != c_out:
        downsample = nn.Sequential(nn.Conv2d(c_in, c_out, 1, stride=stride, bias=False), nn.BatchNorm2d(c_out))
    mods = [Bottleneck(c_in, planes, stride, downsample)] + [Bottleneck(c_out, planes) for _ in range(blocks - 1)]
    return nn.Sequential(*mods), c_out


def _init_resnet(module: nn.Module) -> None:
    """torchvision's ResNet initialisation (Kaiming-normal convolutions, unit BatchNorm)."""
    for m in module.modules():
        if isinstance(m, nn.Conv2d):
            nn.init.kaiming_normal_(m.weight, mode="fan_out", nonlinearity="relu")
        elif isinstance(m, nn.BatchNorm2d):
            nn.init.ones_(m.weight)
            nn.init.zeros_(m.bias)


def _init_vgg(module: nn.Module) -> None:
    """torchvision's VGG initialisation (Kaiming-normal convolutions, N(0, 0.01) linear layers)."""
    for m in module.modules():
        if isinstance(m, nn.Conv2d):
            nn.init.kaiming_normal_(m.weight, mode="fan_out", nonlinearity="relu")
            nn.init.zeros_(m.bias)
        elif isinstance(m, nn.Linear):
            nn.init.normal_(m.weight, 0, 0.01)
            nn.init.zeros_(m.bias)


def _init_fc(hidden: list[nn.Linear]) -> None:
    """He (Kaiming-normal, fan-in) weights and zero biases for the FC layers that a ReLU follows.

    torchvision's VGG classifier init, N(0, 0.01), scales the activations by 0.01 sqrt(fan_in) per layer: 0.32 at
    width 1 and 0.11 at width 0.125 (128 units), so through EM1's 6 FC layers the two logits start ~1e-5 apart
    and the gradients vanish (the default profile's EM1 predicted a constant). He init keeps the scale per layer.
    """
    for m in hidden:
        nn.init.kaiming_normal_(m.weight, mode="fan_in", nonlinearity="relu")
        nn.init.zeros_(m.bias)


class _ResNetStem(nn.Module):
    """conv1 ... conv4_x of ResNet-50 as top-level `conv1`, `bn1`, `layer1`-`layer3` (torchvision names)."""

    def _build_stem(self, width: float) -> int:
        c = scaled(64, width)
        self.conv1 = nn.Conv2d(3, c, kernel_size=7, stride=2, padding=3, bias=False)
        self.bn1 = nn.BatchNorm2d(c)
        self.relu = nn.ReLU(inplace=True)
        self.maxpool = nn.MaxPool2d(kernel_size=3, stride=2, padding=1)
        self.layer1, c = resnet_layer(c, scaled(64, width), RESNET50_LAYERS[0], 1)
        self.layer2, c = resnet_layer(c, scaled(128, width), RESNET50_LAYERS[1], 2)
        self.layer3, c = resnet_layer(c, scaled(256, width), RESNET50_LAYERS[2], 2)
        return c

    def _stem(self, x: torch.Tensor) -> torch.Tensor:
        x = self.maxpool(self.relu(self.bn1(self.conv1(x))))
        return self.layer3(self.layer2(self.layer1(x)))


# ----------------------------------------------------------------------------------------------
# The evaluative networks
# ----------------------------------------------------------------------------------------------
class EvaluativeNet(nn.Module):
    """Common interface: `stem` (frozen part, once per view), `head` (the rest, per grasp), `forward`.

    `forward(images, grasp, view_index=None)`: images (U, 3, s, s) normalised floats, grasp (B, 280); grasp i
    is seen in view `view_index[i]` (identity when None, U == B). The stem runs once per distinct view.

    The grasp vector is standardised inside `head`, (grasp - grasp_mean) / grasp_std, before the first FC layer:
    two non-persistent buffers (not in the state dict), identity unless `set_grasp_scaling` sets them (training,
    from the training rows; `model_files.load_model`, from the file's metadata). Every caller (training, `predict`,
    the simulated evaluation, the trial) passes the raw vector and gets the same inputs from the same model.
    """

    def __init__(self) -> None:
        super().__init__()
        self.register_buffer("grasp_mean", torch.zeros(GRASP_DIM), persistent=False)
        self.register_buffer("grasp_std", torch.ones(GRASP_DIM), persistent=False)

    def set_grasp_scaling(self, mean, std) -> None:
        """Set the grasp vector's standardisation (280 means, 280 stds > 0); (zeros, ones) is none."""
        m = torch.as_tensor(np.asarray(mean, np.float32)).reshape(-1)
        s = torch.as_tensor(np.asarray(std, np.float32)).reshape(-1)
        if m.numel() != GRASP_DIM or s.numel() != GRASP_DIM or not bool(torch.isfinite(m).all()):
            raise ValueError(
                f"set_grasp_scaling: {GRASP_DIM} finite means and stds needed, got {m.numel()}, {s.numel()}"
            )
        if not bool((s > 0).all()) or not bool(torch.isfinite(s).all()):
            raise ValueError("set_grasp_scaling: every std must be finite and > 0")
        self.grasp_mean.copy_(m.to(self.grasp_mean.device))
        self.grasp_std.copy_(s.to(self.grasp_std.device))

    def grasp_scaling(self) -> tuple[list[float], list[float]] | None:
        """(mean, std) as lists (what `model_files.save_model` stores), None when it is the identity."""
        if bool((self.grasp_mean == 0).all()) and bool((self.grasp_std == 1).all()):
            return None
        return self.grasp_mean.cpu().tolist(), self.grasp_std.cpu().tolist()

    def standardise(self, grasp: torch.Tensor) -> torch.Tensor:
        """The network's input from a raw grasp vector (B, 280)."""
        return (grasp - self.grasp_mean) / self.grasp_std

    def head(self, features: torch.Tensor, grasp: torch.Tensor, view_index: torch.Tensor | None) -> torch.Tensor:
        """The trainable part for raw grasp vectors: standardised here, then `_head`."""
        return self._head(features, self.standardise(grasp), view_index)

    spec: ModelSpec
    backbone_prefixes: tuple[str, ...]  # state-dict keys loaded from a backbone file
    ignored_prefixes: tuple[str, ...]  # keys of a torchvision / pretrain state dict that are not ours

    def stem(self, images: torch.Tensor) -> torch.Tensor:
        raise NotImplementedError

    def _head(self, features: torch.Tensor, grasp: torch.Tensor, view_index: torch.Tensor | None) -> torch.Tensor:
        raise NotImplementedError

    def stem_modules(self) -> list[nn.Module]:
        raise NotImplementedError

    def forward(self, images: torch.Tensor, grasp: torch.Tensor, view_index: torch.Tensor | None = None):
        if self.spec.frozen:
            with torch.no_grad():
                feats = self.stem(images)
        else:
            feats = self.stem(images)
        return self.head(feats, grasp, view_index)

    def freeze(self) -> None:
        """Freeze the stem (no gradients; BatchNorm statistics fixed) when the spec says so."""
        for m in self.stem_modules():
            for p in m.parameters():
                p.requires_grad_(not self.spec.frozen)

    def train(self, mode: bool = True):
        super().train(mode)
        if self.spec.frozen:  # frozen layers keep their BatchNorm running statistics: eval mode always
            for m in self.stem_modules():
                m.eval()
        return self

    def trainable_parameters(self) -> list[nn.Parameter]:
        return [p for p in self.parameters() if p.requires_grad]


def _gather(x: torch.Tensor, view_index: torch.Tensor | None) -> torch.Tensor:
    return x if view_index is None else x.index_select(0, view_index)


class EM1(EvaluativeNet):
    """Thesis 5.3.1, Figure 5.5: VGG-16 features + FC-1024 (image), FC-1024 (grasp), add, 4 x FC-1024, FC-2."""

    backbone_prefixes = ("features.",)
    ignored_prefixes = ("classifier.", "avgpool.")

    def __init__(self, spec: ModelSpec) -> None:
        super().__init__()
        self.spec = spec
        w = spec.width
        self.features = vgg16_features(w)
        c5 = scaled(512, w)
        side = spec.image_size // 2**5  # after the 5 poolings
        if side < 1:
            raise ValueError(f"EM1: image_size {spec.image_size} is too small for VGG-16's 5 poolings")
        f = scaled(1024, w)
        self.image_fc = nn.Linear(c5 * side * side, f)
        self.grasp_fc = nn.Linear(GRASP_DIM, f)
        self.fc = nn.Sequential(*[m for _ in range(4) for m in (nn.Linear(f, f), nn.ReLU(inplace=True))])
        self.out = nn.Linear(f, 2)
        self.relu = nn.ReLU()
        # plain tuples (not registered, so the state dict keeps torchvision's names); slicing `features` per batch
        # would build a new Sequential each time
        self._frozen_layers = tuple(self.features[:VGG16_FROZEN])
        self._conv5_layers = tuple(self.features[VGG16_FROZEN:])
        _init_vgg(self)  # the convolutions as torchvision initialises them
        _init_fc([self.image_fc, self.grasp_fc, *(m for m in self.fc if isinstance(m, nn.Linear))])
        self.freeze()

    def stem_modules(self) -> list[nn.Module]:
        return list(self._frozen_layers)

    def stem(self, images: torch.Tensor) -> torch.Tensor:
        for layer in self._frozen_layers:
            images = layer(images)
        return images

    def _head(self, features: torch.Tensor, grasp: torch.Tensor, view_index: torch.Tensor | None) -> torch.Tensor:
        # the whole image pathway depends on the view only: run it once per view, then gather per grasp
        img = features
        for layer in self._conv5_layers:
            img = layer(img)
        img = img.flatten(1)
        img = self.relu(self.image_fc(img))
        h = _gather(img, view_index) + self.relu(self.grasp_fc(grasp))
        return self.out(self.fc(h))


class EM2(_ResNetStem, EvaluativeNet):
    """Thesis 5.3.2, Figure 5.6: ResNet-50 conv1-4, + tiled FC-1024(grasp), conv5_x, GAP, 2 x FC-64, FC-2."""

    backbone_prefixes = ("conv1.", "bn1.", "layer1.", "layer2.", "layer3.")
    ignored_prefixes = ("layer4.", "fc.")  # conv5_x is initialised randomly in the thesis; fc is ImageNet's

    def __init__(self, spec: ModelSpec) -> None:
        super().__init__()
        self.spec = spec
        w = spec.width
        c4 = self._build_stem(w)
        self.grasp_fc = nn.Linear(GRASP_DIM, c4)  # 1024 at width 1: the conv4 map's channels
        self.layer4, c5 = resnet_layer(c4, scaled(512, w), RESNET50_LAYERS[3], 2)
        self.avgpool = nn.AdaptiveAvgPool2d(1)
        f = scaled(64, w)
        self.fc1 = nn.Linear(c5, f)
        self.fc2 = nn.Linear(f, f)
        self.out = nn.Linear(f, 2)
        _init_resnet(self)
        _init_fc([self.grasp_fc, self.fc1, self.fc2])
        self.freeze()

    def stem_modules(self) -> list[nn.Module]:
        return [self.conv1, self.bn1, self.layer1, self.layer2, self.layer3]

    def stem(self, images: torch.Tensor) -> torch.Tensor:
        return self._stem(images)

    def _head(self, features: torch.Tensor, grasp: torch.Tensor, view_index: torch.Tensor | None) -> torch.Tensor:
        g = self.relu(self.grasp_fc(grasp))
        x = _gather(features, view_index) + g[:, :, None, None]  # spatial tiling = broadcasting over the map
        x = self.avgpool(self.layer4(x)).flatten(1)
        x = self.relu(self.fc2(self.relu(self.fc1(x))))
        return self.out(x)


class BackboneClassifier(nn.Module):
    """Backbone + global average pooling + linear -> n_classes: the `pretrain` initialisation's network.

    Trained on the pipeline's colourised views to predict the object class; its state dict then has the
    backbone under torchvision's names (`features.*` for VGG-16, `conv1`/`bn1`/`layer1`-`layer3` for ResNet-50;
    EM2's conv5_x is random in the thesis, so it is not pretrained) and the head under `classifier.*` / `fc.*`,
    which `load_backbone_state_dict` ignores just as it ignores torchvision's ImageNet classifier.
    """

    def __init__(self, arch: str, width: float, n_classes: int) -> None:
        super().__init__()
        if arch not in ("vgg16", "resnet50"):
            raise ValueError(f"BackboneClassifier: arch must be vgg16 or resnet50, got {arch!r}")
        self.arch = arch
        self.pool = nn.AdaptiveAvgPool2d(1)
        if arch == "vgg16":
            self.features = vgg16_features(width)
            self.classifier = nn.Linear(scaled(512, width), n_classes)
            _init_vgg(self)
        else:
            stem = _ResNetStem()
            c4 = stem._build_stem(width)
            for name, mod in stem.named_children():
                self.add_module(name, mod)
            self.fc = nn.Linear(c4, n_classes)
            _init_resnet(self)

    def backbone(self, images: torch.Tensor) -> torch.Tensor:
        if self.arch == "vgg16":
            return self.features(images)
        x = self.maxpool(self.relu(self.bn1(self.conv1(images))))
        return self.layer3(self.layer2(self.layer1(x)))

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        x = self.pool(self.backbone(images)).flatten(1)
        return (self.classifier if self.arch == "vgg16" else self.fc)(x)

    def backbone_state_dict(self) -> dict[str, torch.Tensor]:
        head = ("classifier.", "fc.")
        return {k: v.detach().clone() for k, v in self.state_dict().items() if not k.startswith(head)}


def network(spec: ModelSpec) -> EvaluativeNet:
    """An EM1/EM2 for `spec` with fresh (random) weights and its stem frozen per `spec.init`; nothing loaded."""
    if spec.name not in ARCH:  # eml: local_net.EML (it builds on this module)
        raise ValueError(f"networks.network builds em1 / em2, not {spec.name!r} (local_net.build_eml)")
    return (EM1 if spec.name == "em1" else EM2)(spec)


def build_model(
    spec: ModelSpec, backbone: str | os.PathLike | Mapping[str, torch.Tensor] | None = None, seed: int | None = 0
) -> EvaluativeNet:
    """A fresh EM1/EM2 for `spec` (seeded when `seed` is not None), its backbone loaded from `backbone`.

    `imagenet` and `pretrain` need `backbone` (a torchvision-layout state dict or its file; a missing file is a
    clear error); `scratch` takes none.
    """
    if isinstance(backbone, (str, os.PathLike)) and not os.path.exists(backbone):
        raise FileNotFoundError(_missing_file_message(str(backbone), spec.name))
    if seed is not None:
        torch.manual_seed(seed)
    model = network(spec)
    if spec.init == "scratch":
        if backbone is not None:
            raise ValueError("build_model: init 'scratch' takes no backbone weights")
    elif backbone is None:
        raise ValueError(f"build_model: init {spec.init!r} needs backbone weights (a state dict or its file)")
    else:
        load_backbone_state_dict(model, backbone)
    return model


def _missing_file_message(where: str, name: str) -> str:
    return (
        f"backbone weights {where!r} not found: for init 'imagenet' supply a torchvision {ARCH[name]} state dict"
        " file (nothing is downloaded); for 'pretrain' run the backbone pretraining first"
    )


def load_backbone_state_dict(model: EvaluativeNet, source: str | os.PathLike | Mapping[str, torch.Tensor]) -> None:
    """Load a torchvision-layout backbone into `model`: strict about the backbone keys and shapes.

    torchvision's classifier/fc keys (and, for EM2, `layer4`, random in the thesis) and a `BackboneClassifier`'s
    head are ignored; any other missing or unexpected key, or a shape mismatch (e.g. weights of another width),
    raises a ValueError naming the keys and the file.
    """
    where = "<state dict>"
    if not isinstance(source, Mapping):
        where = str(source)
        if not os.path.exists(where):
            raise FileNotFoundError(_missing_file_message(where, model.spec.name))
        from pipeline.core.formats import load_torch  # checked first when sealed (ours); a user's file as it is

        source = load_torch(where)
        if isinstance(source, Mapping) and "state_dict" in source and isinstance(source["state_dict"], Mapping):
            source = source["state_dict"]  # a file written by model_files.save_state
    own = {k: v for k, v in model.state_dict().items() if k.startswith(model.backbone_prefixes)}
    given = {k: v for k, v in source.items() if not k.startswith(model.ignored_prefixes)}
    missing = sorted(set(own) - set(given))
    unexpected = sorted(set(given) - set(own))
    shapes = sorted(k for k in set(own) & set(given) if tuple(own[k].shape) != tuple(given[k].shape))
    if missing or unexpected or shapes:
        parts = []
        for label, keys in (("missing", missing), ("unexpected", unexpected)):
            if keys:
                parts.append(f"{len(keys)} {label} keys ({', '.join(keys[:6])}{', ...' if len(keys) > 6 else ''})")
        if shapes:
            k = shapes[0]
            parts.append(
                f"{len(shapes)} shape mismatches (first {k}: file {tuple(given[k].shape)}, model {tuple(own[k].shape)};"
                f" built with width {model.spec.width})"
            )
        raise ValueError(f"backbone weights {where} do not fit {model.spec.name}: " + "; ".join(parts))
    model.load_state_dict(given, strict=False)
    model.freeze()
