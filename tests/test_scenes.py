"""Scene sampling respects every range of 5.3.3 / 5.4 (property test) and scenes compose with MjSpec."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # before mujoco loads: its renderer picks the GL backend then


import math  # noqa: E402

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from pipeline.core import transforms as T  # noqa: E402
from pipeline.sim import scenes as S  # noqa: E402

CATALOG = pd.DataFrame(
    {
        "object_id": ["can_a", "mug_a", "fork_a", "box_b"],
        "class_name": ["can", "mug", "fork", "box"],
        "split": ["train", "train", "train", "test"],
        "placement": ["upright_turn", "random", "in_water_cup", "upright_turn"],
        "weight_min_g": [200.0, 250.0, 40.0, 50.0],
        "weight_max_g": [400.0, 350.0, 80.0, 500.0],
        "model_path": ["a", "b", "c", "d"],
    }
)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 6), split=st.sampled_from(["train", "test"]))
def test_every_range(seed, n, split):
    r = S.SceneRanges()
    t = S.sample_scenes(CATALOG, n, np.random.default_rng(seed), split=split, shard=3, ranges=r)
    assert len(t) == n and t.scene_id.is_unique
    objs = CATALOG.set_index("object_id")
    for _, row in t.iterrows():
        o = objs.loc[row.object_id]
        assert o.split == split
        assert abs(row.pos_x) <= 0.05 and abs(row.pos_y) <= 0.05
        assert 0.9 <= row.scale <= 1.1
        assert 0.5 <= row.friction <= 1.0
        assert o.weight_min_g / 1000 <= row.mass_kg <= o.weight_max_g / 1000
        q = np.asarray(row.quat)
        assert abs(np.linalg.norm(q) - 1) < 1e-9
        if row.placement == "upright_turn":  # a pure turn about gravity
            assert abs(q[1]) < 1e-12 and abs(q[2]) < 1e-12
        assert len(row.cam_azimuth) == 20 and 0 <= row.reference_view < 20
        el = np.degrees(row.cam_elevation)
        assert np.all((el >= 30) & (el <= 57))
        assert np.all((np.asarray(row.cam_azimuth) >= 0) & (np.asarray(row.cam_azimuth) <= 2 * math.pi))
        d = np.asarray(row.cam_distance)
        assert np.all((d >= 0.45) & (d <= 0.75))
        tgt = np.array([list(x) for x in row.cam_target])
        assert np.all(np.abs(tgt[:, :2]) <= 0.05) and np.all(tgt[:, 2] == 0)
        eye = S.camera_eye(row.cam_azimuth, row.cam_elevation, row.cam_distance)
        assert np.allclose(np.linalg.norm(eye, axis=1), d)


def test_seeded_and_reproducible():
    a = S.sample_scenes(CATALOG, 3, np.random.default_rng(7), split="train", shard=0)
    b = S.sample_scenes(CATALOG, 3, np.random.default_rng(7), split="train", shard=0)
    pd.testing.assert_frame_equal(a, b)


def test_build_scene_mass_friction_scale_and_rest():
    row = dict(
        scene_id="s",
        placement="upright_turn",
        scale=1.1,
        mass_kg=0.25,
        friction=0.6,
        pos_x=0.02,
        pos_y=-0.01,
        quat=T.yaw_quat(0.3).tolist(),
    )
    sc = S.build_scene(row, S.primitive_object_xml("can", (0.03, 0.05)), with_hand=True)
    m = sc.model
    assert m.body_mass[sc.object_body] == np.float64(0.25) or abs(m.body_mass[sc.object_body] - 0.25) < 1e-12
    assert np.allclose(m.geom_friction[sc.object_geoms, 0], 0.6)
    assert np.allclose(m.geom_size[sc.object_geoms[0], :2], [0.033, 0.055])
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    z = d.geom_xpos[sc.object_geoms[0], 2]
    assert abs(z - 0.055) < 1e-3  # base on the table top (z = 0)
    assert np.allclose(d.xpos[sc.object_body, :2], [0.02, -0.01])
    assert m.opt.impratio == 10 and m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST


def test_in_water_cup_placement():
    row = dict(
        scene_id="s",
        placement="in_water_cup",
        scale=1.0,
        mass_kg=0.06,
        friction=0.8,
        pos_x=0.0,
        pos_y=0.0,
        quat=[1, 0, 0, 0],
    )
    sc = S.build_scene(row, S.primitive_object_xml("box", (0.01, 0.005, 0.09)), with_hand=False)
    d = mujoco.MjData(sc.model)
    mujoco.mj_kinematics(sc.model, d)
    assert d.geom_xpos[sc.object_geoms[0], 2] - 0.09 > 0.005  # standing on the cup's bottom, not the table
