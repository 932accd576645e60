"""The backbone pretraining task (evaluative.pretrain.task; pipeline.grasping.evaluative.pretraining): `class_map`
adds the view's coarse depth / curvature map, read from the whole feature map, to the class."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from pipeline.config import validate_config
from pipeline.core.config import ConfigError
from pipeline.grasping.evaluative import pretraining as PRE
from pipeline.grasping.evaluative.networks import ARCH, BackboneClassifier, ModelSpec, build_model
from pipeline.grasping.evaluative.training import TrainConfig
from tests.conftest import workflow_dag
from tests.helpers.grasp_data import synthetic_grasp_data

pytestmark = pytest.mark.usefixtures("one_torch_thread")  # tests/conftest.py


def blob_views(n: int, size: int = 32, seed: int = 0):
    """One class everywhere (the class target carries nothing); a bright square at a random place per view."""
    data = synthetic_grasp_data(n, 1, size, seed=seed)
    rng = np.random.default_rng(seed)
    images = np.full((n, size, size, 3), 40, np.uint8)
    for i, (r, c) in enumerate(rng.integers(0, size - 8, (n, 2))):
        images[i, r : r + 8, c : c + 8] = 220
    return dataclasses.replace(data, images=images, view_class=np.zeros(n, np.int64))


def test_coarse_map_is_the_cell_mean():
    x = torch.arange(2 * 3 * 16 * 16, dtype=torch.float32).reshape(2, 3, 16, 16)
    want = x.numpy().reshape(2, 3, 8, 2, 8, 2).mean(axis=(3, 5)).reshape(2, -1)
    np.testing.assert_allclose(PRE.coarse_map(x, 8).numpy(), want, rtol=1e-6)


@pytest.mark.parametrize("arch", ["em1", "em2"])
def test_class_map_learns_the_map_and_its_backbone_loads(arch):
    tr, va = blob_views(24, seed=0), blob_views(8, seed=1)
    cfg = TrainConfig(epochs=4, batch_size=8, lr=1e-3, seed=0)
    mapped, m = PRE.pretrain_backbone(arch, 0.125, 32, tr, va, cfg, task="class_map")
    # the head (classifier / fc / map) is not part of the backbone: the keys are class-only's
    assert mapped.keys() == BackboneClassifier(ARCH[arch], 0.125, 1).backbone_state_dict().keys()
    # one class: the loss is the map's error alone, and it falls (the blob's place is in the features)
    assert m["train_loss"].iloc[-1] < 0.7 * m["train_loss"].iloc[0], m["train_loss"].tolist()
    build_model(ModelSpec(arch, 0.125, 32, "pretrain"), mapped)  # loads and freezes as class-only's
    with pytest.raises(ValueError, match="task"):
        PRE.pretrain_backbone(arch, 0.125, 32, tr, va, cfg, task="pose")


def test_the_task_is_a_config_key_that_reaches_the_stage():
    with pytest.raises(ConfigError, match=r"evaluative[.]pretrain[.]task"):
        validate_config({"evaluative": {"pretrain": {"task": "pose"}}})
    c = validate_config({"evaluative": {"pretrain": {"task": "class_map"}}})
    assert workflow_dag().evaluative_params(c, "pretrain_backbone")["pretrain"]["task"] == "class_map"
    assert validate_config({})["evaluative"]["pretrain"]["task"] == "class"


def test_the_function_default_task_is_the_schema_default():
    import inspect

    from pipeline.core.config import schema_default

    default = inspect.signature(PRE.pretrain_backbone).parameters["task"].default
    assert default == schema_default("evaluative.pretrain.task") and default in PRE.PRETRAIN_TASKS
