"""The evaluative networks' files (thesis 5.3): state dicts with JSON metadata, written atomically and sealed, read
back with weights_only=True.

A model file (`save_model`) carries the network's `ModelSpec` in its metadata, so `load_model` rebuilds the network
from the file alone; the pretraining stage writes its backbone with `save_state`.  A network trained with a
standardised grasp vector (`TrainConfig.standardise_grasp`) also carries the training rows' per-feature mean and
std (meta["grasp_mean"], meta["grasp_std"]; `networks.grasp_statistics`), which `load_model` sets on the rebuilt
network, so prediction, the simulated evaluation and the trial all standardise with the training set's numbers.
A file without them (written before this, or trained on the raw vector) loads with the identity: exactly how it
was trained. meta["crop"] (written by the train stage from the dataset's views file) is the crop the network was
trained on (`pipeline.grasping.evaluative.inputs`), set as `model.crop` on load, so the trial crops its reference
view the same way; none in the file: the middle crop. EM-L's file carries meta["patch"] (`model.patch`) likewise. Checkpoints of the epoch loop
(`pipeline.grasping.evaluative.training`) are sealed the same way.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path

import torch

from pipeline.core.formats import load_torch, save_torch
from pipeline.grasping.evaluative import local_net as LN
from pipeline.grasping.evaluative.networks import EvaluativeNet, ModelSpec, network


def cpu_state(state: Mapping[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """A state dict's tensors detached and copied to the CPU (what files and checkpoints hold)."""
    return {k: v.detach().to("cpu", copy=True) for k, v in state.items()}


def save_state(path: str | os.PathLike, state_dict: Mapping[str, torch.Tensor], meta: Mapping | None = None) -> Path:
    """Write {"state_dict": tensors, "meta": JSON text} atomically; loadable with weights_only=True."""
    # atomic and sealed: its SHA-256 in the zip comment, checked by `load_torch` before anything is unpickled
    return save_torch(path, {"state_dict": cpu_state(state_dict), "meta": json.dumps(dict(meta or {}), sort_keys=True)})


def load_state(path: str | os.PathLike) -> tuple[dict[str, torch.Tensor], dict]:
    """(state_dict, meta) from a `save_state` file; a bare state dict gives meta {}. The file is checked first
    (`pipeline.core.formats.load_torch`: a corrupted one raises CorruptFileError and is moved aside)."""
    obj = load_torch(path)
    if isinstance(obj, Mapping) and "state_dict" in obj:
        return dict(obj["state_dict"]), json.loads(obj.get("meta") or "{}")
    return dict(obj), {}


def save_model(model: EvaluativeNet, path: str | os.PathLike, **meta: object) -> Path:
    """`save_state` with the network's spec (and its grasp standardisation, when not the identity) in the metadata,
    so `load_model` rebuilds it from the file alone."""
    scaling = model.grasp_scaling()
    extra = {} if scaling is None else {"grasp_mean": scaling[0], "grasp_std": scaling[1]}
    return save_state(path, model.state_dict(), {"spec": model.spec.to_dict(), **extra, **meta})


def load_model(path: str | os.PathLike, device: torch.device | str | None = None) -> EvaluativeNet:
    """The network saved by `save_model` (or `save_state` with meta["spec"]), in eval mode, its grasp
    standardisation set from meta["grasp_mean"] / meta["grasp_std"] (none in the file: the identity)."""
    state, meta = load_state(path)
    if "spec" not in meta:
        raise ValueError(f"{path}: no model spec in the file's metadata (write it with save_model)")
    spec = ModelSpec(**meta["spec"])
    model = LN.EML(spec) if spec.name == "eml" else network(spec)
    model.load_state_dict(state)
    if ("grasp_mean" in meta) != ("grasp_std" in meta):
        raise ValueError(f"{path}: the metadata has only one of grasp_mean / grasp_std")
    if "grasp_mean" in meta:
        try:
            model.set_grasp_scaling(meta["grasp_mean"], meta["grasp_std"])
        except ValueError as err:
            raise ValueError(f"{path}: bad grasp standardisation in the metadata: {err}") from None
    model.crop = meta.get("crop")  # the trial's crop (inputs.crop_params; None: the middle crop)
    model.patch = meta.get("patch")  # EM-L's patch (patches.patch_params; None: EM1 / EM2)
    return model.to(device or "cpu").eval()
