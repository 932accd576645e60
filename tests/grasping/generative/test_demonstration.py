"""The scripted demonstrator (pipeline/grasping/: grasp_types, grasp_strategy, demonstration, demo_recording,
demo_views; thesis 5.2.1, 5.2.2, 5.2.5, Figure 5.3).

The grasp-type table is complete and consistent; the strategies place the hand where they say; on primitive
objects (a can, a box, a ball) the search finds a qualifying grasp of three types within its budget, records the
real (not the commanded) grip configuration, and the recorded grasp succeeds again when replayed; a type that
cannot be found is recorded as not found; the same seed gives the same search; each demonstration gets 7 views that
see the object; the figure and the MCAP log are written."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import pytest  # noqa: E402

from pipeline.core import transforms as T  # noqa: E402
from pipeline.core.formats import read_parquet, write_parquet  # noqa: E402
from pipeline.core.mcap import mcap_summary, read_mcap  # noqa: E402
from pipeline.grasping.generative import demo_recording as DR  # noqa: E402
from pipeline.grasping.generative import demo_views as DV  # noqa: E402
from pipeline.grasping.generative import demonstration as DEMO  # noqa: E402
from pipeline.grasping.generative import grasp_strategy as GS  # noqa: E402
from pipeline.grasping.generative import grasp_types as GT  # noqa: E402
from pipeline.objects.classes import CLASSES  # noqa: E402
from pipeline.sim import catalog as CAT
from pipeline.sim import hand as H  # noqa: E402
from pipeline.sim import scenes as S  # noqa: E402

SEED = 7
FOUND = ("power_wrap", "palm_down_cylindrical", "spherical")  # on the primitive can, box and ball
CFG = DEMO.DemoConfig(max_tries=32, batch=16, objects_per_type=1, robust_trials=0)  # re-placement: test_demo_robustness


@pytest.fixture(scope="module")
def catalog(tmp_path_factory):
    return CAT.write_primitive_objects(tmp_path_factory.mktemp("prims"))


@pytest.fixture(scope="module")
def demos(catalog):
    return DEMO.demonstrate(catalog, SEED, CFG, types=FOUND)


def test_grasp_type_table_is_complete_and_consistent():
    table = GT.grasp_types_table()
    assert len(GT.GRASP_TYPES) == 10 and list(table.grasp_type_index) == list(range(10))
    assert len(set(table.grasp_type)) == 10 and GT.GRASP_TYPE_NAMES == tuple(table.grasp_type)
    lim = H.ctrl_range()
    bodies = {b.removeprefix(H.PREFIX) for b in H.HandFK().bodies}
    for i, gt in enumerate(GT.GRASP_TYPES):
        assert gt.index == i and GT.grasp_type(i) is gt and GT.grasp_type(gt.name) is gt
        assert gt.classes and set(gt.classes) <= set(CLASSES), gt.name
        assert gt.approach in ("side", "top") and gt.aim in ("axis", "top", "handle", "rim")
        for ctrl in (gt.preshape, gt.closed):
            assert ctrl.shape == (20,) and np.all(ctrl >= lim[:, 0] - 1e-9) and np.all(ctrl <= lim[:, 1] + 1e-9)
        for name in GT.PARAMS:
            lo, hi = gt.range(name)
            assert lo <= hi, (gt.name, name)
        assert all(set(group) <= bodies for group in gt.requires) and set(gt.forbids) <= bodies, gt.name
        assert gt.tcp.shape == (3,) and abs(np.linalg.norm(gt.closing_axis) - 1) < 1e-9
    # every class a type names is a training class of the object set; the table survives Parquet
    covered = {c for g in GT.GRASP_TYPES for c in g.classes}
    assert {"can", "box", "ball", "mug", "bowl", "spatula"} <= covered


def test_grasp_type_table_round_trips(tmp_path):
    write_parquet(GT.grasp_types_table(), tmp_path / "types.parquet", GT.GRASP_TYPE_SCHEMA)
    back = read_parquet(tmp_path / "types.parquet")
    assert list(back.grasp_type) == list(GT.GRASP_TYPE_NAMES)
    assert list(back.classes[5]) == list(GT.GRASP_TYPES[5].classes)


def test_choose_objects_is_seeded_and_respects_classes_and_sizes():
    cat = pd.DataFrame(
        {
            "object_id": ["can_a", "can_b", "can_c", "bottle_a", "can_t", "can_fat"],
            "class_name": ["can", "can", "can", "bottle", "can", "can"],
            "split": ["train"] * 4 + ["test", "train"],
            "dim_x": [0.06, 0.06, 0.06, 0.06, 0.06, 0.12],
            "dim_y": [0.06, 0.06, 0.06, 0.06, 0.06, 0.12],
            "dim_z": [0.12, 0.12, 0.12, 0.2, 0.12, 0.12],
        }
    )
    gt = GT.grasp_type("power_wrap")  # classes can, bottle, ...; fits width <= 8 cm
    a = [o["object_id"] for o in DEMO.choose_objects(cat, gt, np.random.default_rng(1))]
    b = [o["object_id"] for o in DEMO.choose_objects(cat, gt, np.random.default_rng(1))]
    assert a == b and "can_t" not in a and "can_fat" not in a
    assert a[1] == "bottle_a" and set(a) == {"can_a", "can_b", "can_c", "bottle_a"}  # round robin over classes


def _can_scene(radius=0.033, half=0.06):
    row = dict(scene_id="t", placement="upright_turn", scale=1.0, mass_kg=0.3, friction=0.75, pos_x=0.02, pos_y=-0.01,
               quat=list(T.yaw_quat(0.7)))  # fmt: skip
    sc = S.build_scene(row, S.primitive_object_xml("can", (radius, half)))
    base = S.initial_state(sc, settle_s=0.3)
    return sc, base


def test_object_geometry_and_side_strategy_place_the_palm_on_the_can():
    sc, base = _can_scene()
    geo = GS.object_geometry(sc, base)
    assert np.allclose(geo.hi - geo.lo, [0.066, 0.066, 0.12], atol=2e-3)
    gt = GT.grasp_type("power_wrap")
    p = GS.sample_params(gt, np.random.default_rng(0), 12)
    p[:, GT.PARAMS.index("elevation")] = 0.0  # horizontal approaches: the palm's path is a horizontal line
    p[:, GT.PARAMS.index("depth")] = -0.004  # a 4 mm standoff
    w, c, ok = GS.propose(gt, geo, p)
    assert w.shape == (12, 10, 27) and c.shape == (12, 20) and ok.any()
    assert np.allclose(np.linalg.norm(w[..., H.QUAT], axis=-1), 1)
    c0, r0 = H.palm_offset()
    for k in np.flatnonzero(ok):
        rot = T.quat_to_mat(w[k, -1, H.QUAT]) @ r0  # grasp frame at the grip
        palm = w[k, -1, H.POS] + T.quat_to_mat(w[k, -1, H.QUAT]) @ c0
        # the palm centre sits `shift` back along the fingers from the line to the axis, 4 mm off the surface
        shift = p[k, GT.PARAMS.index("shift")]
        on_line = palm + rot[:, 0] * shift
        radial = np.linalg.norm((on_line - geo.pos)[:2])
        assert radial == pytest.approx(0.033 + 0.004, abs=2e-3)
        # the approach is straight, along the palm normal, ending on the grip
        path = w[k, :, H.POS]
        assert np.allclose(
            np.diff(path, axis=0) / np.linalg.norm(np.diff(path, axis=0), axis=1, keepdims=True), rot[:, 2], atol=1e-6
        )
        assert np.allclose(w[k, 0, H.CTRL], H.OPEN) and np.allclose(w[k, -1, H.CTRL], gt.preshape)


def test_aim_that_misses_is_invalid():
    sc, base = _can_scene()
    geo = GS.object_geometry(sc, base)
    gt = GT.grasp_type("rim")  # a rim aim from a bounding box moved 30 cm away: no ray meets the object
    geo.lo, geo.hi = geo.lo + [0.3, 0, 0], geo.hi + [0.3, 0, 0]
    _, _, ok = GS.propose(gt, geo, GS.sample_params(gt, np.random.default_rng(0), 4))
    assert not ok.any()


@pytest.mark.slow
def test_demonstrations_found_recorded_and_replayed(demos):
    t = demos.demos
    assert list(t.grasp_type) == list(FOUND) and t.found.all(), t[["grasp_type", "tries", "qualified"]]
    assert (t.tries <= CFG.max_tries).all() and (t.qualified >= 1).all()
    assert list(t.object_id) == ["can_prim_00", "box_prim_00", "ball_prim_00"]
    for _, d in t.iterrows():
        assert d.lift_gain_m > 0.5 and d.slip_m <= CFG.max_slip_m and d.push_m <= CFG.max_slip_m
        assert GT.grasp_type(d.grasp_type).grip_matches(d.contact_links)
        assert len(d.contact_pos) == 3 * len(d.contact_links) > 0
        # recorded as a demonstration: approach configurations at the 10 waypoints and the real grip joints
        aj = np.reshape(d.approach_joints, (10, 24))
        assert np.allclose(aj[0], H.ctrl_to_joints(np.reshape(d.waypoints, (10, 27))[0, H.CTRL]))
        commanded = H.ctrl_to_joints(d.close_ctrl)
        assert np.abs(np.asarray(d.grip_joints) - commanded).max() > 0.05  # contact stops the fingers
        assert np.linalg.norm(np.asarray(d.grip_wrist_pos) - np.reshape(d.approach_wrist_pos, (10, 3))[-1]) < 0.03
        # the settled-frame grip keeps the wrist's pose relative to the object at the grip
        pos, quat = DR.settled_grip(d)
        rel_settled = np.linalg.inv(DR.pose_mat(d.object_pos, d.object_quat)) @ DR.pose_mat(pos, quat)
        rel_grip = np.linalg.inv(DR.pose_mat(d.object_grip_pos, d.object_grip_quat)) @ DR.pose_mat(
            d.grip_wrist_pos, d.grip_wrist_quat
        )
        assert np.allclose(rel_settled, rel_grip, atol=1e-9)
        # the scene row rebuilds the scene; replaying the recorded grasp succeeds again (same outcome)
        res = DEMO.replay(d)
        o = res.outcomes.iloc[0]
        assert o.success and not o.table_collision
        assert o.lift_gain_m == pytest.approx(d.lift_gain_m, abs=1e-6)
    assert set(demos.trajectories) == {0, 9, 6}
    assert set(demos.attempts.grasp_type) == set(FOUND) and len(demos.attempts) == t.tries.sum()


@pytest.mark.slow
def test_demo_table_round_trips(demos, tmp_path):
    write_parquet(demos.demos, tmp_path / "demos.parquet", DEMO.DEMO_SCHEMA)
    back = read_parquet(tmp_path / "demos.parquet")
    assert len(back) == 3 and np.allclose(np.stack(back.waypoints), np.stack(demos.demos.waypoints))
    assert S.build_scene(DEMO.scene_of(back.iloc[0]), with_hand=False).model.nbody >= 2


def test_not_found_is_recorded_not_faked(catalog):
    cfg = DEMO.DemoConfig(max_tries=8, batch=8, objects_per_type=1, robust_trials=0)
    res = DEMO.demonstrate(catalog, SEED, cfg, types=["precision"])  # five fingertips on a 6 x 8 cm box: too big
    row = res.demos.iloc[0]
    assert not row.found and row.tries == 8 and row.qualified == 0 and row.waypoints is None
    assert row.objects_tried == ["box_prim_00"] and len(res.attempts) == 8 and not res.attempts.qualified.any()
    assert res.trajectories == {}


def test_same_seed_same_search(catalog):
    gt = GT.grasp_type("power_wrap")
    cfg = DEMO.DemoConfig(max_tries=8, batch=8, objects_per_type=1, robust_trials=0)
    runs = []
    for _ in range(2):
        rng = np.random.default_rng(11)
        runs.append(DEMO.search(gt, DEMO.choose_objects(catalog, gt, rng), rng, cfg))
    a, b = (r.attempts.drop(columns=["grip_links"]) for r in runs)
    pd.testing.assert_frame_equal(a, b)
    assert runs[0].best is not None and runs[1].best is not None  # the search succeeds, so the grips compare
    assert np.array_equal(runs[0].best["grip_joints"], runs[1].best["grip_joints"])


@pytest.mark.slow
def test_seven_views_see_the_object(demos):
    views = DV.render_views(demos.demos, SEED, backend="ray")
    assert len(views) == 7 * 3 and set(views.view) == set(range(7))
    for gi, sub in views.groupby("grasp_type_index"):
        d = demos.demos.set_index("grasp_type_index").loc[gi]
        assert len(set(np.round(sub.azimuth, 6))) == 7
        centre = np.asarray(d.object_pos) + T.quat_to_mat(d.object_quat) @ ((np.asarray(d.object_lo) + d.object_hi) / 2)
        half = (np.asarray(d.object_hi) - d.object_lo) / 2
        for _, v in sub.iterrows():
            pts, nrm = DV.decode_cloud(v)
            assert len(pts) > 200 and nrm.shape == pts.shape
            assert np.linalg.norm(v.eye) == pytest.approx(0.6, abs=1e-6)  # from the table centre (5.3.3)
            assert np.allclose(v.target, centre, atol=1e-6)
            # the cloud is the object: within its box (+ noise and the 0.4 cm calibration shift)
            assert np.all(np.abs(pts - centre) <= np.linalg.norm(half) + 0.03)
    again = DV.render_views(demos.demos.iloc[:1], SEED, backend="ray")
    assert again.points.iloc[0] == views.points.iloc[0]  # seeded noise


@pytest.mark.slow
def test_figure_and_mcap(demos, tmp_path):
    views = DV.render_views(demos.demos.iloc[:1], SEED, backend="ray")
    fig = DV.figure_demonstrations(demos.demos, views)
    assert len(fig.axes) >= 3
    # contact points: cloud points within 1 cm of the grip's links exist for the demonstration with views
    d = demos.demos.iloc[0]
    pos, quat = DR.settled_grip(d)
    near = DV.contact_points(np.concatenate([DV.decode_cloud(v)[0] for _, v in views.iterrows()]),
                             DV.link_geoms(pos, quat, d.grip_joints))  # fmt: skip
    assert (near >= 0).sum() > 20
    path = tmp_path / "demos.mcap"
    n = DV.write_mcap(path, demos.demos, demos.trajectories, views, rate_hz=5)
    counts = mcap_summary(path)
    assert sum(counts.values()) == n and counts["/cloud"] == 7 and counts["/demo"] == 3 * 4
    frames = {m["child_frame_id"] for _, _, m in read_mcap(path, ["/tf"])}
    assert {"wrist", "object", "hand/palm", "hand/thdistal", "camera_0"} <= frames


def test_point_link_distance_known_answers():
    geoms = [
        {"link": "a", "type": "capsule", "pos": np.zeros(3), "rot": np.eye(3), "size": np.array([0.01, 0.02, 0])},
        {"link": "b", "type": "box", "pos": np.array([1.0, 0, 0]), "rot": np.eye(3), "size": np.array([0.1, 0.2, 0.3])},
    ]
    p = np.array([[0.03, 0, 0], [0, 0, 0.05], [1.0, 0, 0.35], [1.0, 0, 0]])
    d = DV.point_link_distance(p, geoms)
    assert np.allclose(d[:, 0][:2], [0.02, 0.02]) and np.allclose(d[2:, 1], [0.05, 0.0])
    assert list(DV.contact_points(p, geoms, delta=0.03)) == [0, 0, -1, 1]


def test_in_hand_motion_is_zero_for_a_rigidly_carried_object():
    sc, base = _can_scene()
    lay = DR.state_layout(sc.model)
    hq, _ = DR.hand_addresses(sc.model)
    s0 = base.copy()
    s1 = base.copy()
    q = lay["qpos"].start
    s1[q + hq : q + hq + 3] += [0.1, 0.2, 0.3]  # hand and object moved together
    s1[q + sc.object_qpos : q + sc.object_qpos + 3] += [0.1, 0.2, 0.3]
    trans, rot = DR.in_hand_motion(sc, np.stack([s0, s1])[None], 0, 1)
    assert trans[0] == pytest.approx(0, abs=1e-9) and rot[0] == pytest.approx(0, abs=1e-6)
    moved, turned = DR.object_motion(sc, s0, s1)
    assert moved[0] == pytest.approx(np.sqrt(0.14)) and turned[0] == pytest.approx(0, abs=1e-9)
