"""EM-L's grasp-centred patch (pipeline.grasping.evaluative.patches): a known 3D point lands at the patch centre,
the approach's image direction points along +column whatever it is, the side is metric, and the network trains
through the shared epoch loop on `patch_data`."""

import numpy as np
import pandas as pd
import pytest

from pipeline.config import validate_config
from pipeline.core.config import ConfigError
from pipeline.grasping.evaluative import dataset as DS
from pipeline.grasping.evaluative import local_net as LN
from pipeline.grasping.evaluative import networks as EV
from pipeline.grasping.evaluative import patches as PT

# a 160 x 120 depth image whose middle 96 x 96 is stored at 48 x 48 (as test_crop's)
CAMS = {"fx": np.array([100.0]), "fy": np.array([100.0]), "cx": np.array([79.5]), "cy": np.array([59.5]),
        "width": np.array([160]), "height": np.array([120])}  # fmt: skip
PATCH = {"size_m": 0.2, "size": 24, "render_crop": 96}
Z = 0.6  # the point's depth (m)


def point_at(col: float, row: float, z: float = Z) -> np.ndarray:
    """The camera-frame point seen at stored pixel (col, row) at depth z (pipeline.sim.camera's projection)."""
    u, v = (col + 0.5) * 2 - 0.5 + 32, (row + 0.5) * 2 - 0.5 + 12
    return np.array([(u - 79.5) / 100 * z, -(v - 59.5) / 100 * z, -z])


def centroid(channel: np.ndarray) -> np.ndarray:
    """(column, row) of a patch channel's intensity centroid."""
    w = channel.astype(float)
    rows, cols = np.indices(w.shape)
    return np.array([(w * cols).sum(), (w * rows).sum()]) / w.sum()


def markers(d: tuple[int, int], dz: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A stored view with a red 2 x 2 marker centred on stored pixel (19.5, 25.5) and a green one `d` (columns,
    rows) from it; returns (image (1, 48, 48, 3), the red marker's camera-frame point p at depth Z, the unit
    approach from p towards the green marker's point at depth Z + dz: its image direction is d's)."""
    img = np.zeros((1, 48, 48, 3), np.uint8)
    img[0, 25:27, 19:21, 0] = 255
    img[0, 25 + d[1] : 27 + d[1], 19 + d[0] : 21 + d[0], 1] = 255
    p, q = point_at(19.5, 25.5), point_at(19.5 + d[0], 25.5 + d[1], Z + dz)
    return img, p, (q - p) / np.linalg.norm(q - p)


@pytest.mark.parametrize("d,dz", [((0, -5), 0.0), ((5, 0), 0.0), ((-3, 4), 0.0), ((3, 4), 0.1), ((0, 5), -0.2)])
def test_patch_is_centred_on_the_projection_and_turned_to_the_approach(d, dz):
    img, p, a = markers(d, dz)
    patch = PT.grasp_patches(img, CAMS, np.zeros(1, int), p[None], a[None], PATCH)[0]
    mid = (PATCH["size"] - 1) / 2
    np.testing.assert_allclose(centroid(patch[..., 0]), [mid, mid], atol=0.25)  # the point at the centre
    k = PATCH["size"] / (100 * 48 / 96 * PATCH["size_m"] / Z)  # patch px per stored px: size_m across at depth Z
    green = centroid(patch[..., 1]) - mid
    np.testing.assert_allclose(green, [5 * k, 0], atol=0.35)  # along +column, |d| = 5 stored px away


def test_patch_side_is_metric_and_a_point_behind_the_camera_gives_an_empty_patch():
    img = np.zeros((1, 48, 48, 3), np.uint8)
    img[0, 10:38, 10:38] = 200  # a 28 px square around the stored centre (23.5, 23.5)
    a = np.array([[1.0, 0, 0]])
    near = PT.grasp_patches(img, CAMS, [0], point_at(23.5, 23.5, 0.2)[None], a, PATCH)[0].any(-1).mean()
    far = PT.grasp_patches(img, CAMS, [0], point_at(23.5, 23.5, 0.6)[None], a, PATCH)[0].any(-1).mean()
    # 0.2 m is 50 stored px at 0.2 m (the 28 px square: (28 / 50)^2 of it) and 16.7 px at 0.6 m (all object)
    assert far == 1.0 and near == pytest.approx((28 / 50) ** 2, abs=0.03)
    behind = PT.grasp_patches(img, CAMS, [0], np.array([[0, 0, 0.5]]), a, PATCH)
    assert behind.shape == (1, 24, 24, 3) and not behind.any()


def test_contact_centre_is_the_grasp_frame_of_the_wrist_pose():
    c, r = PT.grasp_frame_offset()
    centre, approach = PT.contact_centres(np.array([[1.0, 2.0, 3.0]]), np.array([[1.0, 0, 0, 0]]))
    np.testing.assert_allclose(centre[0], [1, 2, 3] + c)
    np.testing.assert_allclose(approach[0], r[:, 2])
    turned = PT.contact_centres(np.zeros((1, 3)), np.array([[0.0, 0, 0, 1]]))[1][0]  # 180 degrees about z
    np.testing.assert_allclose(turned, r[:, 2] * [-1, -1, 1], atol=1e-12)


def test_patch_config_key_is_validated():
    assert validate_config({})["evaluative"]["patch"] == {"size_m": 0.18, "size": 32}
    with pytest.raises(ConfigError, match=r"evaluative\.patch\.size_m"):
        validate_config({"evaluative": {"patch": {"size_m": -1}}})
    with pytest.raises(ConfigError, match=r"evaluative\.patch\.size"):
        validate_config({"evaluative": {"patch": {"size": 16}}})
    with pytest.raises(ValueError, match="lacks"):
        PT.patch_params({"size_m": 0.2, "size": 32})


def test_em_l_trains_and_predicts_through_the_shared_loop():
    from pipeline.grasping.evaluative import training as TRN
    from tests.helpers.grasp_data import synthetic_grasp_data

    data = synthetic_grasp_data(n_views=2, grasps_per_view=4, size=32, seed=0)
    rng = np.random.default_rng(0)
    data.patches = rng.integers(0, 255, (len(data), 32, 32, 3), dtype=np.uint8)
    local = LN.patch_data(data)
    assert len(local.images) == len(data) and (local.view_index == np.arange(len(data))).all()
    model = LN.build_eml(EV.ModelSpec(name="eml", width=1.0, image_size=32, init="scratch"), seed=0)
    _, metrics = TRN.train(
        model, local, local, TRN.TrainConfig(epochs=2, batch_size=4, standardise_grasp=True, threads=1)
    )
    p = TRN.predict(model, local)
    assert len(metrics) == 2 and p.shape == (len(data),) and ((p >= 0) & (p <= 1)).all()
    with pytest.raises(ValueError, match="patches"):
        LN.patch_data(synthetic_grasp_data(n_views=2, grasps_per_view=2, size=32, seed=0))
    # a part with no grasps (a profile without validation scenes) has no patches to decode: an empty set
    none = DS.GraspData(np.zeros((0, 32, 32, 3), np.uint8), np.zeros(0, np.int64), np.zeros(0, np.int64),
                        np.zeros((0, DS.GRASP_DIM), np.float32), np.zeros(0, np.int64), np.zeros(0, np.float32), pd.DataFrame())  # fmt: skip
    assert len(LN.patch_data(none)) == 0


def test_em_l_trains_from_scratch_on_its_patch_and_the_trial_ranks_with_it_only_when_trained():
    """train[eml]: init scratch and the patch's side whatever evaluative.init / image_size say, no backbone input;
    build_dataset gets the patch with the render's crop; GEA-L is a trial method only when eml is a model."""
    from types import SimpleNamespace

    from tests.conftest import rule, workflow_dag

    dag = workflow_dag()
    c = validate_config(
        {"evaluative": {"models": ["em1", "eml"], "init": "pretrain"}, "trial": {"methods": ["gm", "geal"]}}
    )
    p = dag.train_params(c, "eml")
    assert (p["init"], p["image_size"]) == ("scratch", c["evaluative"]["patch"]["size"])
    assert dag.train_params(c, "em1")["init"] == "pretrain"
    rules = SimpleNamespace(
        build_dataset=rule(grasps="r/{split}.parquet", views="r/{split}_views.parquet"),
        pretrain_backbone=rule(weights="r/{model}_backbone.pt"),
        train=rule(weights="r/{model}.pt"),
        has=lambda name: True,
    )
    assert "backbone" not in dag.train_inputs(c, rules, "eml") and "backbone" in dag.train_inputs(c, rules, "em1")
    patch = dag.evaluative_params(c, "build_dataset")["patch"]
    assert PT.patch_params(patch) == {**c["evaluative"]["patch"], "render_crop": c["sim"]["camera"]["crop"]}
    assert dag.trial_methods(c, rules) == ["gm", "geal"]
    c["evaluative"]["models"] = ["em1"]
    assert dag.trial_methods(c, rules) == ["gm"]
    assert dag.evaluative_params(c, "build_dataset")["patch"] is None  # no EM-L, no patches: its keys rerun nothing
