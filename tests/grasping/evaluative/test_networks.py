"""EM1/EM2 (thesis 5.3.1-5.3.2): full-size shapes and parameter counts, torchvision-layout loading, freezing.

`tests/data/torchvision_layout.json` lists every key, shape and dtype of torchvision 0.28.0's `vgg16()` and
`resnet50()` state dicts (weights=None). It stands in for importing torchvision, whose 0.28.0 wheel on the
package index is the CUDA build and does not import beside the CPU build of torch 2.13 the project pins; it was
written once from that wheel's own model code (`{k: (v.shape, v.dtype) for k, v in vgg16().state_dict().items()}`).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch

from pipeline.grasping.evaluative.model_files import save_state
from pipeline.grasping.evaluative.networks import (
    EM1,
    EM2,
    VGG16_FROZEN,
    BackboneClassifier,
    ModelSpec,
    build_model,
    load_backbone_state_dict,
    network,
)
from pipeline.grasping.evaluative.preprocessing import preprocess
from pipeline.grasping.evaluative.training import predict
from tests.helpers.grasp_data import synthetic_grasp_data

LAYOUT = json.loads((Path(__file__).parents[2] / "data" / "torchvision_layout.json").read_text())["models"]
DTYPES = {"float32": torch.float32, "int64": torch.int64}


pytestmark = pytest.mark.usefixtures("one_torch_thread")  # tests/conftest.py


def torchvision_state_dict(arch: str, seed: int = 0) -> dict[str, torch.Tensor]:
    """A torchvision-layout state dict (all keys, classifier/fc included) with random values."""
    g = torch.Generator().manual_seed(seed)
    out = {}
    for key, shape, dtype in LAYOUT[arch]:
        if key.startswith(("classifier.", "fc.")):  # ignored by the loader: a broadcast zero saves as 4 bytes
            out[key] = torch.zeros(()).expand(shape)
        elif DTYPES[dtype] == torch.int64:
            out[key] = torch.randint(0, 100, shape, generator=g)
        else:
            out[key] = (
                torch.randn(shape, generator=g).abs() + 0.1 if "running_var" in key else torch.randn(shape, generator=g)
            )
    return out


def n_params(arch: str, prefixes: tuple[str, ...]) -> int:
    """Learnable parameters of torchvision's layout under `prefixes` (BatchNorm buffers excluded)."""
    buffers = ("running_mean", "running_var", "num_batches_tracked")
    return sum(
        int(np.prod(shape)) for key, shape, _ in LAYOUT[arch] if key.startswith(prefixes) and not key.endswith(buffers)
    )


def linear(i: int, o: int) -> int:
    return i * o + o


def test_layout_file_is_torchvisions_architecture():
    # known totals of torchvision's vgg16 / resnet50 (138,357,544 and 25,557,032 parameters)
    assert n_params("vgg16", ("",)) == 138_357_544
    assert n_params("resnet50", ("",)) == 25_557_032


def test_em1_full_size_forward_and_parameter_count():
    torch.manual_seed(0)
    model = network(ModelSpec("em1", 1.0, 224, "imagenet")).eval()
    with torch.no_grad():
        out = model(torch.randn(2, 3, 224, 224), torch.randn(2, 280))
    assert out.shape == (2, 2)
    # VGG-16 features (14,714,688) + FC-1024 on the 7x7x512 map + FC-1024 on the grasp + 4 x FC-1024 + FC-2
    expected = n_params("vgg16", ("features.",))
    expected += linear(512 * 7 * 7, 1024) + linear(280, 1024) + 4 * linear(1024, 1024) + linear(1024, 2)
    assert expected == 44_894_018
    assert sum(p.numel() for p in model.parameters()) == expected
    # frozen: conv1_1 ... conv4_3 (features 0-22, with pool1-4 up to index 23); trained: conv5_1-5_3 and the FCs
    trainable = {n.split(".")[1] for n, p in model.named_parameters() if p.requires_grad and n.startswith("features.")}
    assert trainable == {"24", "26", "28"}
    convs = [i for i, m in enumerate(model.features) if isinstance(m, torch.nn.Conv2d)]
    assert len(convs) == 13 and convs[-3:] == [24, 26, 28] and VGG16_FROZEN == 24


def test_em2_full_size_forward_and_parameter_count():
    torch.manual_seed(0)
    model = network(ModelSpec("em2", 1.0, 224, "imagenet")).eval()
    with torch.no_grad():
        feats = model.stem(torch.randn(1, 3, 224, 224))
        assert feats.shape == (1, 1024, 14, 14)  # the conv4 map the tiled grasp vector is added to (5.3.2)
        out = model.head(feats, torch.randn(2, 280), torch.tensor([0, 0]))  # forward = head(stem(images))
    assert out.shape == (2, 2)
    # ResNet-50 conv1-conv5_x without its fc (23,508,032) + FC-1024 grasp + 2 x FC-64 + FC-2
    expected = n_params("resnet50", ("conv1.", "bn1.", "layer"))
    expected += linear(280, 1024) + linear(2048, 64) + linear(64, 64) + linear(64, 2)
    assert expected == 23_931_202
    assert sum(p.numel() for p in model.parameters()) == expected
    assert all(p.requires_grad for p in model.layer4.parameters())
    assert not any(p.requires_grad for m in (model.conv1, model.layer1, model.layer3) for p in m.parameters())


@pytest.mark.parametrize("name,arch", [("em1", "vgg16"), ("em2", "resnet50")])
def test_backbone_keys_and_shapes_match_torchvision(name, arch):
    model = network(ModelSpec(name, 1.0, 224, "scratch"))
    own = {k: tuple(v.shape) for k, v in model.state_dict().items() if k.startswith(model.backbone_prefixes)}
    tv = {k: tuple(s) for k, s, _ in LAYOUT[arch] if k.startswith(model.backbone_prefixes)}
    assert own == tv


@pytest.mark.parametrize("name,arch", [("em1", "vgg16"), ("em2", "resnet50")])
def test_load_torchvision_state_dict(name, arch, tmp_path):
    sd = torchvision_state_dict(arch)
    path = tmp_path / f"{arch}.pt"
    torch.save(sd, path)
    model = build_model(ModelSpec(name, 1.0, 224, "imagenet"), path)
    got = model.state_dict()
    keys = ["features.0.weight", "features.28.bias"] if name == "em1" else ["conv1.weight", "layer3.5.bn3.running_var"]
    for k in keys:
        assert torch.equal(got[k], sd[k])
    if name == "em2":  # conv5_x stays randomly initialised (5.3.2)
        assert not torch.equal(got["layer4.0.conv1.weight"], sd["layer4.0.conv1.weight"])


def test_load_errors_name_keys_and_file(tmp_path):
    spec = ModelSpec("em1", 1.0, 224, "imagenet")
    with pytest.raises(FileNotFoundError, match="nowhere.pt"):
        build_model(spec, tmp_path / "nowhere.pt")
    with pytest.raises(ValueError, match="needs backbone weights"):
        build_model(spec)
    sd = torchvision_state_dict("vgg16")
    del sd["features.10.weight"]
    sd["features.99.weight"] = torch.zeros(1)
    path = tmp_path / "broken.pt"
    torch.save(sd, path)
    with pytest.raises(ValueError, match=r"broken\.pt.*1 missing keys \(features\.10\.weight\).*features\.99\.weight"):
        build_model(spec, path)
    with pytest.raises(ValueError, match="shape mismatches.*width 0.5"):
        build_model(ModelSpec("em1", 0.5, 224, "imagenet"), torchvision_state_dict("vgg16"))


def test_frozen_batchnorm_stays_in_eval_mode():
    model = network(ModelSpec("em2", 0.125, 64, "pretrain")).train()
    assert not model.bn1.training and not model.layer3[0].bn1.training
    assert model.layer4[0].bn1.training  # conv5_x trains, its BatchNorm too
    scratch = network(ModelSpec("em2", 0.125, 64, "scratch")).train()
    assert scratch.bn1.training and all(p.requires_grad for p in scratch.parameters())


@pytest.mark.parametrize("name", ["em1", "em2"])
def test_view_index_gather_equals_per_grasp_images(name):
    torch.manual_seed(1)
    model = network(ModelSpec(name, 0.125, 64, "scratch")).eval()
    images, grasp = torch.randn(3, 3, 64, 64), torch.randn(5, 280)
    vi = torch.tensor([2, 0, 0, 1, 2])
    with torch.no_grad():
        a = model(images, grasp, vi)
        b = model(images[vi], grasp)
    torch.testing.assert_close(a, b, rtol=1e-5, atol=1e-5)


@pytest.mark.parametrize("name", ["em1", "em2"])
def test_predict_with_cached_stem_equals_full_network(name):
    data = synthetic_grasp_data(n_views=5, grasps_per_view=3, size=48, seed=3)
    torch.manual_seed(2)
    model = network(ModelSpec(name, 0.125, 32, "pretrain")).eval()
    p = predict(model, data, batch_size=4, view_batch=2)  # chunks over views and grasps
    with torch.no_grad():
        x = preprocess(data.images, 32)[torch.as_tensor(data.view_index)]
        full = torch.softmax(model(x, torch.as_tensor(data.grasp)).double(), 1)[:, 1].numpy()
    np.testing.assert_allclose(p, full, rtol=1e-5, atol=1e-6)
    assert p.shape == (len(data),) and ((p >= 0) & (p <= 1)).all()


@pytest.mark.parametrize("arch,name", [("vgg16", "em1"), ("resnet50", "em2")])
def test_backbone_classifier_state_loads_into_em(arch, name, tmp_path):
    clf = BackboneClassifier(arch, 0.25, n_classes=7)
    assert clf(torch.randn(2, 3, 64, 64)).shape == (2, 7)
    model = build_model(ModelSpec(name, 0.25, 64, "pretrain"), clf.backbone_state_dict())
    k = "features.26.weight" if name == "em1" else "layer2.1.conv2.weight"
    assert torch.equal(model.state_dict()[k], clf.state_dict()[k])
    # the whole classifier (its head is ignored) from a save_state file, into a scratch-built model
    path = save_state(tmp_path / "bb.pt", clf.state_dict(), {"arch": arch})
    other = network(ModelSpec(name, 0.25, 64, "pretrain"))
    load_backbone_state_dict(other, path)
    assert torch.equal(other.state_dict()[k], clf.state_dict()[k])


def test_small_width_is_small():
    assert isinstance(network(ModelSpec("em1", 0.25, 112, "scratch")), EM1)
    em2 = network(ModelSpec("em2", 0.25, 112, "scratch"))
    assert isinstance(em2, EM2) and em2.grasp_fc.out_features == 256 and em2.fc1.out_features == 16


@pytest.mark.parametrize("width", [0.125, 1.0])
def test_em1_initial_outputs_depend_on_the_input(width):
    """He-initialised FC layers: with torchvision VGG's N(0, 0.01) the 6 FC layers shrank the logit differences to
    ~1e-6 at width 0.125 (a constant prediction that never trained)."""
    data = synthetic_grasp_data(n_views=8, grasps_per_view=4, size=64, seed=0)
    torch.manual_seed(0)
    model = network(ModelSpec("em1", width, 64, "pretrain")).eval()
    with torch.no_grad():
        out = model(preprocess(data.images, 64), torch.as_tensor(data.grasp), torch.as_tensor(data.view_index))
    assert float((out[:, 1] - out[:, 0]).std()) > 1e-2
