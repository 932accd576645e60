"""Scene sampling (Sections 5.3.3 and 5.4, Table 5.1): every draw inside its range (property test), every draw
distributed as the thesis says (Kolmogorov-Smirnov and chi-square tests on a fixed seed, ranges from the config
schema's defaults), and scenes compose with MjSpec."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # before mujoco loads: its renderer picks the GL backend then


import math  # noqa: E402

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import pytest  # noqa: E402
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from scipy import stats  # noqa: E402

from pipeline.config import validate_config  # noqa: E402
from pipeline.core import transforms as T  # noqa: E402
from pipeline.objects.classes import WEIGHT_RANGES_G  # noqa: E402
from pipeline.sim import scene_sampling as SAMP  # noqa: E402
from pipeline.sim import scenes as S  # noqa: E402
from pipeline.sim import stages as SS  # noqa: E402

SIM = validate_config({})["sim"]  # the schema's defaults: the ranges every profile uses unless it overrides them
RANGES = SIM["scenes"]
VIEWS = SIM["views_per_scene"]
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


def _uniform(lo, hi):
    return stats.uniform(lo, hi - lo).cdf


def test_schema_ranges_are_the_thesis_ranges():
    """Section 5.3.3 / 5.4: a 10 cm square, scale [0.9, 1.1], friction [0.5, 1], 20 views at elevation 30-57 deg and
    45-75 cm (the schema is where every other test and the stages take them from)."""
    assert RANGES == {"square": 0.10, "scale": [0.9, 1.1], "friction": [0.5, 1.0], "elevation_deg": [30.0, 57.0],
                      "distance": [0.45, 0.75]}  # fmt: skip
    assert VIEWS == 20


def test_table_5_1_weights():
    """Table 5.1 (grams), as printed in the thesis, is the one weight table (objects.classes.WEIGHT_RANGES_G); a
    catalogue without weight columns falls back to it."""
    table_5_1 = {
        "bottle": (30, 70), "bowl": (50, 400), "box": (50, 500), "can": (200, 400), "cup": (30, 330),
        "fork": (40, 80), "pan": (150, 450), "plate": (40, 80), "scissors": (50, 150), "shaker": (100, 160),
        "spatula": (40, 80), "spoon": (40, 80), "teacup": (150, 250), "teapot": (500, 800), "jug": (80, 200),
        "knife": (50, 150), "mug": (250, 350), "funnel": (40, 80), "ball": (50, 70), "dustpan": (100, 150),
    }  # fmt: skip
    assert WEIGHT_RANGES_G == table_5_1
    for cls, rng in table_5_1.items():
        assert S.weight_range_g({"class_name": cls}) == rng
        assert S.weight_range_g({"class_name": cls, "weight_min_g": float("nan"), "weight_max_g": 1.0}) == rng


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 6), split=st.sampled_from(["train", "test"]))
def test_every_range(seed, n, split):
    sim = {**SIM, "scenes_per_shard": n}
    t = SS.sample_scenes(CATALOG, sim, split, 3, np.random.default_rng(seed))
    assert len(t) == n and t.scene_id.is_unique
    objs = CATALOG.set_index("object_id")
    half = RANGES["square"] / 2
    for _, row in t.iterrows():
        o = objs.loc[row.object_id]
        assert o.split == split
        assert abs(row.pos_x) <= half and abs(row.pos_y) <= half
        assert RANGES["scale"][0] <= row.scale <= RANGES["scale"][1]
        assert RANGES["friction"][0] <= row.friction <= RANGES["friction"][1]
        assert o.weight_min_g / 1000 <= row.mass_kg <= o.weight_max_g / 1000
        q = np.asarray(row.quat)
        assert abs(np.linalg.norm(q) - 1) < 1e-9
        if row.placement == "upright_turn":  # a pure turn about gravity
            assert abs(q[1]) < 1e-12 and abs(q[2]) < 1e-12
        assert len(row.cam_azimuth) == VIEWS and 0 <= row.reference_view < VIEWS
        el = np.degrees(row.cam_elevation)
        assert np.all((el >= RANGES["elevation_deg"][0]) & (el <= RANGES["elevation_deg"][1]))
        assert np.all((np.asarray(row.cam_azimuth) >= 0) & (np.asarray(row.cam_azimuth) <= 2 * math.pi))
        d = np.asarray(row.cam_distance)
        assert np.all((d >= RANGES["distance"][0]) & (d <= RANGES["distance"][1]))
        tgt = np.array([list(x) for x in row.cam_target])
        assert np.all(np.abs(tgt[:, :2]) <= half) and np.all(tgt[:, 2] == 0)
        eye = S.camera_eye(row.cam_azimuth, row.cam_elevation, row.cam_distance)
        assert np.allclose(np.linalg.norm(eye, axis=1), d)


@pytest.fixture(scope="module")
def many_scenes():
    """3,000 scenes of the train split (three objects, one per placement rule) from one fixed seed, through the
    stage body with the schema's defaults."""
    return SS.sample_scenes(CATALOG, {**SIM, "scenes_per_shard": 3000}, "train", 0, np.random.default_rng(20190101))


P_MIN = 1e-3  # fixed seed, so deterministic; a stuck or shifted sampler gives p far below this


@pytest.mark.parametrize(
    "name, values, cdf",
    [
        ("pos_x", lambda t: t.pos_x, _uniform(-RANGES["square"] / 2, RANGES["square"] / 2)),
        ("pos_y", lambda t: t.pos_y, _uniform(-RANGES["square"] / 2, RANGES["square"] / 2)),
        ("scale", lambda t: t.scale, _uniform(*RANGES["scale"])),
        ("friction", lambda t: t.friction, _uniform(*RANGES["friction"])),
        ("camera elevation", lambda t: np.degrees(np.concatenate(t.cam_elevation.to_list())),
         _uniform(*RANGES["elevation_deg"])),
        ("camera azimuth", lambda t: np.concatenate(t.cam_azimuth.to_list()), _uniform(0, 2 * math.pi)),
        ("camera distance", lambda t: np.concatenate(t.cam_distance.to_list()), _uniform(*RANGES["distance"])),
        ("look-at x", lambda t: np.array([p[0] for ts in t.cam_target for p in ts]),
         _uniform(-RANGES["square"] / 2, RANGES["square"] / 2)),
        ("look-at y", lambda t: np.array([p[1] for ts in t.cam_target for p in ts]),
         _uniform(-RANGES["square"] / 2, RANGES["square"] / 2)),
    ],
    ids=lambda x: x if isinstance(x, str) else "",
)  # fmt: skip
def test_uniform_ranges(many_scenes, name, values, cdf):
    """Section 5.3.3 / 5.4: each of these is uniform over its whole range (not just inside it)."""
    x = np.asarray(values(many_scenes), float)
    assert stats.kstest(x, cdf).pvalue > P_MIN, name


def test_weights_are_uniform_in_each_class_range(many_scenes):
    """Table 5.1: weight uniform in the class's range, per object (here: the catalogue's columns)."""
    objs = CATALOG.set_index("object_id")
    for oid, group in many_scenes.groupby("object_id"):
        lo, hi = objs.loc[oid, ["weight_min_g", "weight_max_g"]]
        assert stats.kstest(group.mass_kg * 1000, _uniform(lo, hi)).pvalue > P_MIN, oid


def test_weights_fall_back_to_table_5_1():
    cat = CATALOG.drop(columns=["weight_min_g", "weight_max_g"])
    t = SS.sample_scenes(cat, {**SIM, "scenes_per_shard": 1500}, "train", 0, np.random.default_rng(7))
    for cls, group in t.groupby("class_name"):
        lo, hi = WEIGHT_RANGES_G[cls]
        assert stats.kstest(group.mass_kg * 1000, _uniform(lo, hi)).pvalue > P_MIN, cls


def test_orientations(many_scenes):
    """A uniform turn about gravity for `upright_turn` and `in_water_cup`; a uniform 3D rotation for `random`
    (mugs and cups, Section 5.4): then the rotated z axis is uniform on the sphere, each coordinate U(-1, 1)."""
    q = np.stack(many_scenes.quat.to_list())
    turned = many_scenes.placement.isin(["upright_turn", "in_water_cup"]).to_numpy()
    assert np.all(q[turned][:, 1:3] == 0)
    yaw = 2 * np.arctan2(q[turned][:, 3], q[turned][:, 0])
    assert stats.kstest(yaw, _uniform(0, 2 * math.pi)).pvalue > P_MIN
    z_axis = T.quat_to_mat(q[~turned])[:, :, 2]
    assert len(z_axis) > 500
    for c in range(3):
        assert stats.kstest(z_axis[:, c], _uniform(-1, 1)).pvalue > P_MIN, c


def test_objects_and_reference_views_are_equally_likely(many_scenes):
    """Each object of the split equally likely; the reference view uniform over the 20 views (5.3.3 step 4)."""
    counts = many_scenes.object_id.value_counts().reindex(["can_a", "mug_a", "fork_a"]).to_numpy()
    assert stats.chisquare(counts).pvalue > P_MIN
    views = np.bincount(many_scenes.reference_view, minlength=VIEWS)
    assert len(views) == VIEWS and stats.chisquare(views).pvalue > P_MIN
    assert (many_scenes.placement == many_scenes.object_id.map(CATALOG.set_index("object_id").placement)).all()


def test_seeded_and_reproducible():
    a = SAMP.sample_scenes(CATALOG, 3, np.random.default_rng(7), split="train", shard=0)
    b = SAMP.sample_scenes(CATALOG, 3, np.random.default_rng(7), split="train", shard=0)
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


# ----------------------------------------------------------------------------------------------
# The settled state (render and grasp the same scene)
# ----------------------------------------------------------------------------------------------
def _tilted_box_row(**kw):
    """A box dropped in a random orientation (the `random` placement of mugs and cups): it tips over and turns
    while settling, as the thesis's randomly placed objects do."""
    q = T.random_quat(np.random.default_rng(3))
    return dict(scene_id="tilt", placement="random", scale=1.0, mass_kg=0.3, friction=0.8, pos_x=0.01, pos_y=-0.02,
                quat=q.tolist(), **kw)  # fmt: skip


BOX = (0.02, 0.03, 0.05)


def test_settling_moves_a_randomly_placed_object_and_the_row_stores_where_it_rests():
    src = S.primitive_object_xml("box", BOX)
    row = S.settle_row(_tilted_box_row(), src)
    sc = S.build_scene(row, src, with_hand=False)
    q0 = sc.model.qpos0[sc.object_qpos : sc.object_qpos + 7]
    moved = np.linalg.norm(np.asarray(row["settled_pos"]) - q0[:3])
    turned = 2 * np.arccos(min(1.0, abs(float(np.dot(row["settled_quat"], q0[3:])))))
    assert moved > 0.004 and np.degrees(turned) > 5  # the placement is not the scene that is grasped
    assert row["at_rest"] and row["settled_speed"] < 0.002 and 0.3 <= row["settled_after_s"] < 3.0
    # at rest: a box lies on a face, its lowest corner on the table
    d = mujoco.MjData(sc.model)
    d.qpos[:] = S.settled_qpos(sc)
    mujoco.mj_kinematics(sc.model, d)
    assert abs(S.geom_lowest_z(sc.model, d, int(sc.object_geoms[0]))) < 1e-3
    assert row["cup_pos"] is None


def test_the_settled_state_is_at_rest_in_the_grasping_scene():
    """The pose settled without the hand stays put in the scene with the hand (parked): the grasps start from
    the state the views show."""
    src = S.primitive_object_xml("box", BOX)
    row = S.settle_row(_tilted_box_row(), src)
    sc = S.build_scene(row, src, with_hand=True)
    m = sc.model
    d = mujoco.MjData(m)
    mujoco.mj_setState(m, d, S.initial_state(sc), mujoco.mjtState.mjSTATE_FULLPHYSICS)
    d.mocap_pos[0], d.mocap_quat[0] = [0, 0, 2.0], [1, 0, 0, 0]  # the executor's control sets the mocap
    start = d.qpos[sc.object_qpos : sc.object_qpos + 7].copy()
    assert np.allclose(start[:3], row["settled_pos"]) and np.allclose(start[3:], row["settled_quat"])
    for _ in range(int(1.0 / m.opt.timestep)):
        mujoco.mj_step(m, d)
    end = d.qpos[sc.object_qpos : sc.object_qpos + 7]
    assert np.linalg.norm(end[:3] - start[:3]) < 1e-3
    assert 2 * np.arccos(min(1.0, abs(float(end[3:] @ start[3:])))) < np.radians(0.5)


def test_a_scene_row_rebuilds_the_exact_state_after_a_parquet_round_trip(tmp_path):
    from pipeline.core.formats import read_parquet, write_parquet

    src = S.primitive_object_xml("box", BOX)
    cat = pd.DataFrame({"object_id": ["b"], "class_name": ["cup"], "split": ["train"], "placement": ["random"],
                        "model_path": ["x"]})  # fmt: skip
    table = SAMP.sample_scenes(cat, 2, np.random.default_rng(1), split="train", shard=0)
    table = pd.DataFrame([S.settle_row(r.to_dict(), src) for _, r in table.iterrows()])
    write_parquet(table, tmp_path / "s.parquet", S.SCENE_SCHEMA)
    back = read_parquet(tmp_path / "s.parquet")
    for (_, a), (_, b) in zip(table.iterrows(), back.iterrows()):
        qa = S.settled_qpos(S.build_scene(a.to_dict(), src))
        qb = S.settled_qpos(S.build_scene(b.to_dict(), src))
        assert np.array_equal(qa, qb)


def test_in_water_cup_rows_store_the_cup():
    src = S.primitive_object_xml("box", (0.01, 0.005, 0.09))
    row = dict(scene_id="s", placement="in_water_cup", scale=1.0, mass_kg=0.06, friction=0.8, pos_x=0.02, pos_y=0.01,
               quat=T.yaw_quat(0.2).tolist())  # fmt: skip
    out = S.settle_row(row, src)
    assert np.allclose(out["cup_pos"], [0.02, 0.01, 0.0])
    # the utensil leans on the cup's wall or stands on its bottom: inside the cup, above the table
    r = np.hypot(out["settled_pos"][0] - 0.02, out["settled_pos"][1] - 0.01)
    assert r < S.CUP_INNER_RADIUS and out["settled_pos"][2] > 0.004
    # a moved placement point does not move the stored cup
    sc = S.build_scene({**out, "pos_x": 0.3}, src, with_hand=False)
    assert np.allclose(sc.model.body("cup").pos, [0.02, 0.01, 0.0])


def test_a_split_without_objects_is_an_error_naming_it():
    """Never borrow training objects for test scenes."""
    train_only = CATALOG[CATALOG.split == "train"]
    with pytest.raises(ValueError, match="split 'test' has no objects"):
        SAMP.sample_scenes(train_only, 2, np.random.default_rng(0), split="test", shard=0)
    with pytest.raises(ValueError, match="'test'"):
        SS.sample_scenes(train_only, {**SIM, "scenes_per_shard": 1}, "test", 0, np.random.default_rng(0))


def test_the_floor_is_physics_only():
    """A floor 75 cm down catches knocked-off objects; the depth sensor's geom groups (0-2) do not include it."""
    sc = S.build_scene(_tilted_box_row(), S.primitive_object_xml("box", BOX), with_hand=False)
    g = sc.floor_geom
    assert sc.model.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE and sc.model.geom_pos[g][2] == S.FLOOR_Z
    assert sc.model.geom_group[g] > 2
