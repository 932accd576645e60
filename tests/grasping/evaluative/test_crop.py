"""The networks' crop (thesis 5.3; evaluative.crop, pipeline.grasping.evaluative.inputs): the object crop is centred
on the object, its side is a fixed metric size at the object's depth, the grasp positions are taken about the point
its centre sees, and the model file carries the crop to the trial."""

import numpy as np
import pytest

from pipeline.config import validate_config
from pipeline.core.config import ConfigError
from pipeline.grasping.evaluation import trial_methods as TM
from pipeline.grasping.evaluative import dataset as DS
from pipeline.grasping.evaluative import inputs as INP
from pipeline.grasping.evaluative import model_files as MF
from pipeline.grasping.evaluative import networks as EV

# a 160 x 120 depth image whose middle 96 x 96 is stored at 48 x 48
CAMS = {"fx": np.array([100.0]), "fy": np.array([100.0]), "cx": np.array([79.5]), "cy": np.array([59.5]),
        "width": np.array([160]), "height": np.array([120])}  # fmt: skip
CROP = {"mode": "object", "size_m": 0.1, "render_crop": 96, "depth_range": [0.3, 1.2]}


def blob(rows, cols, z, s=48):
    """One stored view: an object over `rows` x `cols` at depth z (colourise's depth channel), curvature 128."""
    img = np.zeros((1, s, s, 3), np.uint8)
    c0 = round(255 * (1 - (z - 0.3) / 0.9))
    img[0, rows, cols] = (c0, 128, 128)
    return img


def test_object_crop_is_centred_on_the_object_and_its_origin_is_what_the_centre_sees():
    img = blob(slice(4, 12), slice(30, 40), 0.6)  # centroid (7.5, 34.5), off the image centre
    top, left, side, origin = INP.crop_boxes(img, CAMS, CROP)
    f = 100.0 * 48 / 96  # focal length in stored pixels
    assert side[0] == round(0.1 * f / 0.6)  # 8 px: 0.1 m at 0.6 m
    assert abs(top[0] + (side[0] - 1) / 2 - 7.5) <= 0.5 and abs(left[0] + (side[0] - 1) / 2 - 34.5) <= 0.5
    x, y, z = origin[0]
    assert z == pytest.approx(-0.6, abs=0.004)  # the object's depth, along the camera's -z
    # projected back (pipeline.sim.camera: u = cx + f x / -z, v = cy - f y / -z), then into the stored image
    u, v = 79.5 + 100 * x / -z, 59.5 - 100 * y / -z
    col, row = (u + 0.5 - (160 - 96) // 2) * 48 / 96, (v + 0.5 - (120 - 96) // 2) * 48 / 96
    assert col == pytest.approx(left[0] + side[0] / 2) and row == pytest.approx(top[0] + side[0] / 2)
    crops, _, _ = DS.network_inputs(img, CAMS, np.zeros((0, 270)), np.zeros((0, 3)), np.zeros((0, 4)),
                                 np.zeros(0, int), np.zeros(0, int), 16, CROP)  # fmt: skip
    mask = crops[0].any(-1)
    assert mask.mean() > 0.7  # the object fills the input (it was 80 of 2304 px of the stored view)


def test_object_crop_side_is_metric_and_the_middle_crop_is_the_whole_image():
    near = INP.crop_boxes(blob(slice(20, 28), slice(20, 28), 0.5), CAMS, CROP)[2][0]
    far = INP.crop_boxes(blob(slice(20, 28), slice(20, 28), 1.0), CAMS, CROP)[2][0]
    assert (near, far) == (10, 5)  # twice as far: half the pixels
    top, left, side, origin = INP.crop_boxes(blob(slice(4, 12), slice(30, 40), 0.6), CAMS, {"mode": "centre"})
    assert (top[0], left[0], side[0]) == (0, 0, 48) and not origin.any()


def test_grasp_positions_are_taken_about_the_crop_origin():
    img = blob(slice(4, 12), slice(30, 40), 0.6)
    origin = INP.crop_boxes(img, CAMS, CROP)[3][0]
    rng = np.random.default_rng(0)
    wps, eye, quat = rng.normal(size=(3, 270)), rng.normal(size=(3, 3)), rng.normal(size=(3, 4))
    plain = DS.grasp_vectors(wps, eye, quat, np.array([0, 1, 2]))
    _, vec, _ = DS.network_inputs(img, CAMS, wps, eye, quat, np.array([0, 1, 2]), np.zeros(3, int), 16, CROP)
    diff = (plain - vec)[:, :270].reshape(3, 10, 27)
    np.testing.assert_allclose(diff[..., :3], np.broadcast_to(origin, (3, 10, 3)), atol=1e-6)
    assert not diff[..., 3:].any() and np.array_equal(plain[:, 270:], vec[:, 270:])


def test_object_extent_is_the_mask_box_sides():
    img = np.zeros((2, 20, 20, 3), np.uint8)
    img[0, 2:5, 3:10, 1] = 7
    w, e = INP.object_extent(img)
    assert (w.tolist(), e.tolist()) == ([3, 0], [7, 0])


def test_crop_config_key_is_validated():
    assert validate_config({})["evaluative"]["crop"] == {"mode": "centre", "size_m": 0.18}
    with pytest.raises(ConfigError, match=r"evaluative\.crop\.mode"):
        validate_config({"evaluative": {"crop": {"mode": "tight"}}})
    with pytest.raises(ValueError, match="lacks"):
        INP.crop_params({"mode": "object", "size_m": 0.2})
    assert INP.crop_params(None) == {"mode": "centre"}


def test_model_file_carries_the_crop_to_the_trial(tmp_path, monkeypatch):
    net = EV.network(EV.ModelSpec(name="em1", width=0.0625, image_size=32, init="scratch"))
    path = MF.save_model(net, tmp_path / "em1.pt", crop=CROP)
    assert MF.load_model(path).crop == CROP
    assert MF.load_model(MF.save_model(net, tmp_path / "old.pt")).crop is None  # an older file: the middle crop
    seen = []
    monkeypatch.setattr(TM, "trial_data", lambda c, v, size, crop: seen.append(crop) or 1 / 0)
    with pytest.raises(ZeroDivisionError):
        TM.network_rankers({"gea1": path})["gea1"](None, {}, None)
    assert seen == [CROP]
