"""The generative grasp model GM (thesis Section 5.2): contact models (Eq. 5.3-5.4, 5.2.5 filter), the configuration
model (Eq. 5.5-5.6), storage without pickle, query densities (Eq. 5.7), batched generation (Eq. 5.8) with the
two-stage selection, determinism, and the acceptance test: a model learned from a demonstrated power grasp of a can
transfers to a 10 % larger can and its top-ranked grasp lifts it in simulation."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from pipeline.core import transforms as T  # noqa: E402
from pipeline.core.formats import read_parquet, write_parquet  # noqa: E402
from pipeline.grasping.generative import generation as GN  # noqa: E402
from pipeline.grasping.generative import hand_geometry as HG  # noqa: E402
from pipeline.grasping.generative import model as G  # noqa: E402
from pipeline.grasping.generative import transfer as XFER  # noqa: E402
from pipeline.grasping.generative.surface import SurfaceCloud  # noqa: E402
from pipeline.sim import candidates as K  # noqa: E402
from pipeline.sim import hand as H  # noqa: E402
from tests.helpers import gm as GMH  # noqa: E402

CAN = (0.033, 0.06)
BIG = (0.033 * 1.1, 0.06 * 1.1)  # 10 % larger in every dimension
DEMO_EYE = (0.55, 0.25, 0.45)
FAST = G.GMParams(n_seeds=3000, anneal_steps=(4, 8), query_kernels=1000)


@pytest.fixture(scope="module")
def demo(executor):
    """A scripted side power grasp of a can, recorded as a demonstration, and the can's cloud from one view."""
    w, c = K.side_power_grasp((0.0, 0.0), CAN[0], 0.095)
    d, ok = GMH.record_demonstration(GMH.primitive_scene("can", CAN), w, c, executor, "power_wrap")
    assert ok, "the scripted demonstration must lift the can"
    cloud = GMH.view_cloud(GMH.primitive_scene("can", CAN, with_hand=False), DEMO_EYE, rng=np.random.default_rng(0))
    return d, cloud


@pytest.fixture(scope="module")
def model(demo):
    d, cloud = demo
    return G.learn_model(d, cloud, view=0, model_id="power_wrap-can-v0")


def test_params_mirror_a_config():
    p = G.GMParams()
    assert G.GMParams.from_config(p.to_config()) == p
    assert G.GMParams.from_config({"n_seeds": 10, "anneal_steps": [1, 2]}).anneal_steps == (1, 2)
    with pytest.raises(KeyError):
        G.GMParams.from_config({"no_such_parameter": 1})


def test_demonstration_from_a_demonstrator_record(demo):
    d, _ = demo
    row = {
        "grasp_type_index": 0,
        "grasp_type": "power_wrap",
        "found": True,
        "object_id": "can",
        "waypoints": d.approach.ravel().tolist(),
        "close_ctrl": d.close_ctrl.tolist(),
        "grip_joints": d.grip_joints.tolist(),
        "grip_wrist_pos_settled": d.grip_pos.tolist(),
        "grip_wrist_quat_settled": d.grip_quat.tolist(),
    }
    back = G.Demonstration.from_record(row)
    assert back.grasp_type == G.GRASP_TYPES[0] and back.grasp_type_index == 0
    for k in ("approach", "grip_joints", "grip_pos", "grip_quat", "close_ctrl"):
        assert np.array_equal(getattr(back, k), getattr(d, k)), k
    with pytest.raises(ValueError):
        G.Demonstration.from_record({**row, "found": False})
    # `grip_relation` "commanded": the wrist where the demonstrator put it, not re-expressed on the settled object
    moved = {**row, "grip_wrist_pos": (d.grip_pos + 0.1).tolist(), "grip_wrist_quat": [0.0, 1.0, 0.0, 0.0]}
    cmd = G.Demonstration.from_record(moved, "commanded")
    assert np.allclose(cmd.grip_pos, d.grip_pos + 0.1) and np.allclose(cmd.grip_quat, [0, 1, 0, 0])
    assert np.array_equal(G.Demonstration.from_record(moved).grip_pos, d.grip_pos)
    with pytest.raises(ValueError, match="grasping.gm.grip_relation"):
        G.Demonstration.from_record(row, "grip")


def test_link_surface_distances_are_analytic():
    geo = HG.hand_geometry()
    fk = geo.fk
    cap = next(p for p in geo.prims if p.body == fk.index("ffdistal"))
    r, half = cap.size[0], cap.size[1]
    axis_pt = cap.pos + cap.rot[:, 2] * half * 0.5
    side = cap.rot[:, 0]
    pts = np.stack([axis_pt + side * (r + 0.004), axis_pt + side * (r - 0.002), axis_pt])
    d, n = geo.link_sdf("ffdistal", pts)
    assert d == pytest.approx([0.004, -0.002, -r], abs=1e-9)
    assert np.allclose(n[:2], side)
    box = next(p for p in geo.prims if p.body == fk.index("palm") and p.kind == "box")
    face = box.pos + box.rot[:, 1] * (box.size[1] + 0.003)
    d, n = geo.link_sdf("palm", face[None])
    assert d[0] == pytest.approx(0.003, abs=1e-9) and np.allclose(n[0], box.rot[:, 1])
    # every collision geom is covered by spheres, the swept set is palm + wrist + forearm
    assert set(np.unique(geo.sphere_body)) == set(np.unique([p.body for p in geo.prims]))
    assert {fk.bodies[b] for b in np.unique(geo.sphere_body[geo.sphere_swept])} == {
        H.PREFIX + b for b in HG.SWEPT_BODIES
    }


def test_contact_model_of_the_demonstration(demo, model):
    d, cloud = demo
    counts = {c.link: len(c) for c in model.contacts}
    assert "palm" in counts and counts["palm"] > 200
    assert sum(k.startswith("th") for k in counts) >= 1 and sum(k.startswith("ff") for k in counts) >= 1
    for c in model.contacts:
        assert len(c) >= G.GMParams().min_contact_points
        assert np.all(c.distance < 0.01) and np.allclose(c.weights, np.exp(-50 * c.distance**2))
        assert np.allclose(np.linalg.norm(c.pose_quat, axis=1), 1)
        assert np.all(c.bandwidth >= G.GMParams().feature_bandwidth_floor)
    # Kernels reproduce the link pose: point frame x stored pose = the demonstrated link pose.
    xpos, xmat = HG.hand_geometry().fk(d.grip_pos, d.grip_quat, d.grip_joints[None])
    palm = next(c for c in model.contacts if c.link == "palm")
    b = HG.hand_geometry().fk.index("palm")
    frames = cloud.frames
    # find the kernels' points: those within delta of the palm, in cloud order
    sdf, _ = HG.hand_geometry().link_sdf("palm", (cloud.points - xpos[0, b]) @ xmat[0, b])
    near = np.flatnonzero(np.abs(sdf) < 0.01)
    f = frames[near[0]]
    p = cloud.points[near[0]] + f @ palm.pose_pos[0]
    assert np.allclose(p, xpos[0, b], atol=1e-9)
    # A stricter minimum drops links; a 180 degree filter keeps more points.
    strict = G.learn_model(d, cloud, params=G.GMParams(min_contact_points=10**6))
    assert strict.contacts == []
    loose = G.learn_model(d, cloud, params=G.GMParams(normal_filter_deg=180.0))
    assert sum(map(len, loose.contacts)) >= sum(map(len, model.contacts))


def test_normal_filter_drops_points_facing_away():
    """5.2.5: points whose normals do not face the link (e.g. the far side of a thin object) are dropped."""
    geo = HG.hand_geometry()
    fk = geo.fk
    xpos, xmat = fk(np.zeros(3), np.array([1.0, 0, 0, 0]), np.zeros(24))
    b = fk.index("palm")
    box = next(p for p in geo.prims if p.body == b and p.kind == "box")
    rng = np.random.default_rng(0)
    uv = rng.uniform(-0.8, 0.8, (200, 2)) * box.size[[0, 2]]
    local = box.pos + np.column_stack([uv[:, 0], np.full(200, box.size[1] + 0.004), uv[:, 1]]) @ box.rot.T
    pts = xpos[0, b] + local @ xmat[0, b].T
    out = xmat[0, b] @ box.rot[:, 1]  # the palm face's outward normal
    for sign, expect in ((-1, 200), (+1, 0)):  # facing the palm / facing away from it
        nrm = np.tile(sign * out, (200, 1))
        cloud = SurfaceCloud(pts, nrm, np.zeros(200), np.zeros(200), np.tile(np.cross(out, [0, 0, 1.0]), (200, 1)))
        models = G.learn_contacts(cloud, xpos[0], xmat[0], geo, G.GMParams(), links=("palm",))
        assert (len(models[0]) if models else 0) == expect


def test_configuration_model(model):
    cfg = model.config
    p = G.GMParams()
    assert cfg.ctrl.shape == (p.config_kernels, H.NCTRL)
    assert cfg.t.min() == -1 and cfg.t.max() == p.config_beta
    assert np.allclose(cfg.weights, np.exp(-np.abs(cfg.t)) / np.exp(-np.abs(cfg.t)).sum())
    i0 = np.argmin(np.abs(cfg.t))
    assert np.allclose(cfg.ctrl[i0, G.FINGER_CTRL], model.grip_ctrl[G.FINGER_CTRL], atol=0.02)  # t = 0: the grip
    assert np.allclose(cfg.ctrl[0], model.approach[0, H.CTRL])  # t = -1: the start of the approach
    lo, hi = H.ctrl_range().T
    assert np.all(cfg.ctrl >= lo - 1e-12) and np.all(cfg.ctrl <= hi + 1e-12)
    flex = H.ACTUATORS.index("FFJ2")
    assert cfg.ctrl[-1, flex] > model.grip_ctrl[flex]  # t > 0 closes further than the grip (beta)


def test_configuration_model_beta_bounds_both_sides(model):
    """Eq. 5.5: gamma in [-beta, beta], so beta < 1 keeps the kernels near the grip on the approach side too (the
    open configurations of the approach's start, t = -1, are left out) and beta = 1 is the notes' [-1, 1]."""
    ctrl = model.approach[:, H.CTRL]
    full = G.learn_config(ctrl, model.grip_ctrl, G.GMParams(config_beta=1.0))
    near = G.learn_config(ctrl, model.grip_ctrl, G.GMParams(config_beta=0.3))
    assert full.t.min() == -1.0 and near.t.min() == -0.3 and near.t.max() == 0.3
    f = G.FINGER_CTRL
    path = np.vstack([ctrl, model.grip_ctrl[None]])[:, f]
    length = np.linalg.norm(np.diff(path, axis=0), axis=1).sum()  # t is path distance / this
    start = np.linalg.norm(ctrl[0, f] - model.grip_ctrl[f])
    reach = np.linalg.norm(near.ctrl[:, f] - model.grip_ctrl[f], axis=1).max()
    assert np.linalg.norm(full.ctrl[0, f] - model.grip_ctrl[f]) == pytest.approx(start)
    assert reach <= 0.3 * max(length, start) + 1e-9 < start  # no kernel opens the hand back towards the start
    i0 = np.argmin(np.abs(near.t))
    assert np.allclose(near.ctrl[i0, f], model.grip_ctrl[f], atol=0.02)
    assert np.allclose(near.weights, np.exp(-np.abs(near.t)) / np.exp(-np.abs(near.t)).sum())


def test_model_round_trip(tmp_path, model):
    path = G.save_model(model, tmp_path / "m.npz")
    back = G.load_model(path)
    a, b = G.model_arrays(model), G.model_arrays(back)
    assert a.keys() == b.keys()
    for k in a:
        assert np.array_equal(a[k], b[k]), k
    assert back.links == model.links and back.model_id == model.model_id
    with np.load(path, allow_pickle=False) as z:  # plain arrays only
        assert all(z[k].dtype != object for k in z.files)
    summary = G.models_summary([model, back])
    assert len(summary) == 2 * len(HG.CONTACT_LINKS)
    assert set(summary.columns) >= {"grasp_type", "view", "link", "n_points"}


def test_query_density_peaks_at_the_demonstrated_pose(demo, model):
    """Transferred onto its own cloud, the palm's query density is high at the demonstrated palm pose and low at
    the same pose moved 5 cm away or turned 90 degrees."""
    d, cloud = demo
    dens = XFER.build_query_densities([model], cloud, np.random.default_rng(0), G.GMParams())
    li = [ld.link for ld in dens.links].index("palm")
    geo = HG.hand_geometry()
    xpos, xmat = geo.fk(d.grip_pos, d.grip_quat, d.grip_joints[None])
    b = geo.fk.index("palm")
    pos = np.stack([xpos[0, b], xpos[0, b] + [0.05, 0, 0], xpos[0, b]])
    turn = T.rot_to_quat(xmat[0, b] @ T.axis_angle_mat(np.array([0, 0, 1.0]), np.pi / 2))
    quat = np.stack([T.rot_to_quat(xmat[0, b]), T.rot_to_quat(xmat[0, b]), turn])
    m = np.zeros(3, int)
    q = dens.density(li, dens.neighbours(li, m, pos, quat, 16), pos, quat)
    assert q[0] > 0.5 and q[1] < 0.01 * q[0] and q[2] < 0.01 * q[0]
    ld = dens.links[li]
    assert ld.weight.sum() == pytest.approx(1.0) and len(ld.weight) == G.GMParams().query_kernels


def test_select_two_stage():
    rng = np.random.default_rng(0)
    ll = rng.normal(size=200)
    types = np.where(np.arange(200) < 150, 0, rng.integers(1, 10, 200))  # type 0 dominates the top
    ll[:150] += 3
    stage = GN.select_two_stage(ll, types, 40, 10, 0.5)
    assert (stage == "global").sum() == 20 and (stage == "type").sum() == 20
    top = np.argsort(-ll)[:20]
    assert set(np.flatnonzero(stage == "global")) == set(top)
    per_type = np.bincount(types[stage == "type"], minlength=10)
    assert per_type.max() - per_type.min() <= 1  # spread evenly over the 10 types
    # a type with no candidates leaves its share to the others; ineligible ones are never chosen
    stage = GN.select_two_stage(ll, np.minimum(types, 4), 40, 10, 0.5, eligible=np.arange(200) % 7 != 0)
    assert (stage != "").sum() == 40 and not np.any(stage[np.arange(200) % 7 == 0] != "")


def test_same_seed_same_candidates(demo, model):
    _, cloud = demo
    a = GN.generate([model], cloud, np.random.default_rng(7), FAST, n_select=10)
    b = GN.generate([model], cloud, np.random.default_rng(7), FAST, n_select=10)
    c = GN.generate([model], cloud, np.random.default_rng(8), FAST, n_select=10)
    threaded = GN.generate(
        [model], cloud, np.random.default_rng(7), G.GMParams(**{**FAST.__dict__, "threads": 2}), n_select=10
    )
    for k, v in a.as_dict().items():
        assert np.array_equal(v, b.as_dict()[k]), k
        assert np.array_equal(v, threaded.as_dict()[k]), k
    assert not np.array_equal(a.waypoints, c.waypoints)
    assert len(a) == round(round(FAST.n_seeds * 0.1) * 0.1)
    assert np.all(np.diff(a.log_likelihood) <= 0) and list(a.rank) == list(range(len(a)))
    assert np.allclose(a.log_likelihood, a.ll_contact + a.ll_config + a.ll_collision)
    assert a.waypoints.shape == (len(a), 10, 27) and np.allclose(np.linalg.norm(a.waypoints[..., 23:27], axis=-1), 1)
    assert (a.selection_stage != "").sum() == 10

    # The demonstrated approach, moved rigidly onto each new grip: waypoints relative to the last are the demo's.
    def relative(w):
        inv = np.broadcast_to(T.quat_conj(w[-1, 23:27]), (len(w), 4))
        return T.quat_rotate(inv, w[:, 20:23] - w[-1, 20:23]), T.quat_mul(inv, w[:, 23:27])

    (dp, dq), (gp, gq) = relative(model.approach), relative(a.waypoints[0])
    assert np.allclose(gp, dp, atol=1e-9) and np.allclose(np.abs(np.sum(gq * dq, axis=1)), 1, atol=1e-9)
    w = a.waypoints[0]
    assert np.allclose(w[:-1, :20], model.approach[:-1, :20])  # demonstrated finger targets on the approach
    lo, hi = H.ctrl_range().T
    assert np.all(a.close_ctrl >= lo - 1e-12) and np.all(a.close_ctrl <= hi + 1e-12)


def test_closing_targets_squeeze_along_the_demonstrated_closing(demo, model):
    """Closing targets = the grip configuration moved `squeeze_rad` along each flexed joint's closing direction
    (so the servos press on a new object); joints the demonstration did not move keep their grip targets."""
    _, cloud = demo
    p = G.GMParams(**{**FAST.__dict__, "squeeze_rad": 0.3})
    g = GN.generate([model], cloud, np.random.default_rng(3), p, n_select=5)
    travel = model.close_ctrl - model.approach[0, :20]
    moved = np.abs(travel) > p.squeeze_min_travel
    assert moved.any() and not moved.all()
    grip = g.waypoints[:, -1, :20]
    lo, hi = H.ctrl_range().T
    expect = np.clip(grip + 0.3 * np.sign(travel) * moved, lo, hi)
    assert np.allclose(g.close_ctrl, expect)
    assert np.allclose(g.close_ctrl[:, ~moved], grip[:, ~moved])


def test_closing_squeezes_only_what_the_demonstrated_closing_moved():
    """Known answer (`squeeze_joints`): a demonstration that pre-shapes the index on the approach (FFJ2 0 -> 1.2)
    and holds it while its closing moves the thumb (THJ3 0.3 -> 0.97).  "approach" squeezes both joints from the
    approach's start; "closing" only the thumb, so the hooked index stays at the candidate's configuration."""
    from types import SimpleNamespace

    ff, th = H.ACTUATORS.index("FFJ2"), H.ACTUATORS.index("THJ3")
    approach = np.zeros((3, H.NWAYPOINT))
    approach[1:, ff] = 1.2
    approach[:, th] = 0.3
    close = approach[-1, H.CTRL].copy()
    close[th] = 0.97
    mod = SimpleNamespace(approach=approach, close_ctrl=close)
    ctrl = close[None].copy()
    ctrl[0, th] = 0.6  # the candidate's thumb stops short of the demonstration's target
    lo, hi = H.ctrl_range().T
    for joints, squeezed in (("approach", [ff, th]), ("closing", [th])):
        p = G.GMParams(squeeze_rad=0.2, squeeze_joints=joints)
        expect = ctrl[0].copy()
        expect[squeezed] += 0.2
        assert np.allclose(GN.closing_targets(mod, ctrl, p)[0], np.clip(expect, lo, hi)), joints
    with pytest.raises(ValueError, match="grasping.gm.squeeze_joints"):
        GN.closing_targets(mod, ctrl, G.GMParams(squeeze_joints="thumb"))


def test_contact_gain_normalisation_shifts_a_model_by_its_links(demo, model):
    """`gain` scores each modelled link by its gain over a missing contact: every candidate of a model moves by the
    same constant (links x -missing_contact_log), so within one model the search and its order are unchanged."""
    _, cloud = demo
    runs = {
        mode: GN.generate(
            [model], cloud, np.random.default_rng(5), G.GMParams(**{**FAST.__dict__, "contact_normalise": mode}), 5
        )
        for mode in ("sum", "gain")
    }
    a, b = runs["sum"], runs["gain"]
    shift = len(model.contacts) * -FAST.missing_contact_log
    assert np.array_equal(a.waypoints, b.waypoints)
    assert np.allclose(b.ll_contact - a.ll_contact, shift)


def test_candidates_table_schema(tmp_path, demo, model):
    _, cloud = demo
    g = GN.generate([model], cloud, np.random.default_rng(1), FAST, n_select=5)
    df = GN.candidates_table("s-0", g, selected_only=True)
    write_parquet(df, tmp_path / "c.parquet", GN.GM_CANDIDATE_SCHEMA)
    back = read_parquet(tmp_path / "c.parquet")
    assert len(back) == 5 and set(back.source) == {"gm"} and set(back.selection_stage) <= {"global", "type"}
    w, c = K.unpack(back)
    assert w.shape == (5, 10, 27) and c.shape == (5, 20)


@pytest.mark.slow
def test_transfer_to_a_larger_can_lifts_it(model, executor):
    """Learned on a demonstrated can grasp, transferred to a 10 % larger can seen from
    another side (a single noisy view, no calibration shift), the top-ranked grasp lifts it in simulation."""
    cloud = GMH.view_cloud(
        GMH.primitive_scene("can", BIG, with_hand=False), (0.45, -0.35, 0.5), rng=np.random.default_rng(5)
    )
    p = G.GMParams(n_seeds=10000, anneal_steps=(10, 40))
    g = GN.generate([model], cloud, np.random.default_rng(0), p, n_select=10)
    o = executor.run(GMH.primitive_scene("can", BIG), g.waypoints[:3], g.close_ctrl[:3]).outcomes
    assert o.success.iloc[0], o
    assert not o.table_collision.iloc[0]


def test_collision_term_is_lower_for_a_pose_inside_the_object(model, demo):
    """Eq. 5.8's collision term through GM's own objective: the demonstrated grip, the same hand pushed 2 and 4 cm
    into the can, and lifted 30 cm clear of it. The deeper the hand, the lower log-likelihood's collision part; a
    hand in free space pays nothing."""
    from pipeline.grasping.generative import objective as OBJ

    d, cloud = demo
    p = G.GMParams()
    geo = HG.hand_geometry()
    dens = XFER.build_query_densities([model], cloud, np.random.default_rng(0), p, geo)
    obj = OBJ.Objective([model], dens, OBJ.CollisionField(cloud, p), geo, p, GN.Timer())
    grip = np.asarray(d.grip_pos, float)
    inward = -grip[:2] / np.linalg.norm(grip[:2])  # towards the can's axis, horizontally
    offsets = [np.zeros(3), 0.02 * np.r_[inward, 0], 0.04 * np.r_[inward, 0], np.array([0, 0, 0.3])]
    pos = np.stack([grip + o for o in offsets])
    quat = np.tile(np.asarray(d.grip_quat, float), (4, 1))
    ctrl = np.tile(H.OPEN, (4, 1))
    parts, *_ = obj(np.zeros(4, int), pos, quat, ctrl, np.zeros(4, int))
    collision = parts[:, 2]
    assert collision[3] == 0.0  # far from the object and the table
    assert collision[0] > collision[1] > collision[2], collision
    assert collision[2] < collision[0] - 1.0  # 4 cm deep costs whole nats


@pytest.mark.slow
def test_gm_beats_random_on_a_new_can(model, executor):
    """The README's claim, behaviourally: on the 10 % larger can seen from another side, GM's 10 top-ranked
    grasps succeed more often than 20 of the random source's around the same cloud (its defaults, the
    baseline of Table 5.2's comparison): at least twice as often and by 30 points, one-sided Fisher exact p < 0.05
    (measured: 10/10 against 1/20)."""
    cloud = GMH.view_cloud(
        GMH.primitive_scene("can", BIG, with_hand=False), (0.45, -0.35, 0.5), rng=np.random.default_rng(5)
    )
    g = GN.generate([model], cloud, np.random.default_rng(0), G.GMParams(n_seeds=10000, anneal_steps=(10, 40)), 10)
    rnd = K.random_candidates(cloud.points, cloud.normals, np.random.default_rng(0), 20)
    scene = GMH.primitive_scene("can", BIG)
    gm = executor.run(scene, g.waypoints[:10], g.close_ctrl[:10]).outcomes
    rand = executor.run(scene, rnd["waypoints"], rnd["close_ctrl"]).outcomes
    from scipy.stats import fisher_exact

    rate = {name: o.success[o.counted].mean() for name, o in (("gm", gm), ("random", rand))}
    assert gm.counted.sum() >= 5 and rand.counted.sum() >= 10, (gm.counted.sum(), rand.counted.sum())
    assert rate["gm"] >= 2 * rate["random"] and rate["gm"] >= rate["random"] + 0.3, rate
    s_gm, n_gm = int(gm.success[gm.counted].sum()), int(gm.counted.sum())
    s_rd, n_rd = int(rand.success[rand.counted].sum()), int(rand.counted.sum())
    p = fisher_exact([[s_gm, n_gm - s_gm], [s_rd, n_rd - s_rd]], alternative="greater").pvalue
    assert p < 0.05, (rate, p)  # one-sided exact test: GM's success rate above random's
