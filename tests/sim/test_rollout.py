"""The open-loop executor: a scripted power grasp lifts a can and fails 20 cm away; a heavy low-friction object
slips more than a light high-friction one under the same pinch (Figure 5.11's effect); blow-ups are recorded as
`unstable`; table collisions are flagged; a knocked-off ball is `dropped` and lands on the floor; success needs the
object in the hand through the hold (5.3.3); statistics ignore table collisions and grasps that start inside the
object (5.5); MCAP trajectories read back."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # before mujoco loads: its renderer picks the GL backend then


import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from pipeline.core.mcap import McapLog, mcap_summary, read_mcap  # noqa: E402
from pipeline.core.stats import wilson  # noqa: E402
from pipeline.sim import candidates as K  # noqa: E402
from pipeline.sim import hand as H  # noqa: E402
from pipeline.sim import rollout as R  # noqa: E402
from pipeline.sim import rollout_mcap as RM  # noqa: E402
from pipeline.sim import scenes as S  # noqa: E402
from pipeline.sim import sensors as SN  # noqa: E402
from tests.helpers.scenes import primitive_scene  # noqa: E402

CAN = (0.033, 0.06)


def scene(kind="can", size=CAN, mass=0.3, friction=0.8, pos_x=0.0):
    return primitive_scene(kind, size, mass=mass, friction=friction, pos=(pos_x, 0.0))


def test_control_sequence_phases():
    w, c = K.side_power_grasp((0, 0), CAN[0], 0.095)
    t = R.Timing()
    seq = R.control_sequence(w[None], c, 0.002, t)
    assert seq.shape == (1, 3000, 27)
    n_app = 750
    assert np.allclose(seq[0, n_app - 1], w[-1])  # approach ends on the last waypoint
    assert np.allclose(seq[0, n_app + 249, H.CTRL], c)  # closed after close_s
    assert seq[0, -1, 22] == pytest.approx(w[-1, 22] + t.lift_height)  # lifted
    assert np.allclose(np.linalg.norm(seq[0, :, H.QUAT], axis=1), 1)
    assert np.all(np.diff(seq[0, :n_app, 20]) <= 1e-12)  # monotone approach along -x


def test_power_grasp_lifts_a_can_and_fails_20cm_away(executor):
    sc = scene()
    here, c = K.side_power_grasp((0.0, 0.0), CAN[0], 0.095)
    away, _ = K.side_power_grasp((0.2, 0.0), CAN[0], 0.095)
    res = executor.run(sc, np.stack([here, away]), c, keep=1)
    o = res.outcomes
    assert list(o.outcome) == ["success", "failure"]
    assert o.lift_gain_m[0] > 0.9 and abs(o.lift_gain_m[1]) < 0.05
    assert o.hold_trans_m[0] < 0.01 and o.hold_rot_rad[0] < 0.2
    assert not o.table_collision.any() and o.contacts_end[0] > 0
    # held: in contact at every step of the hold, millimetres from its pose relative to the palm
    assert o.hold_contact_frac[0] == 1.0 and o.hold_slip_m[0] < 0.01 and o.lift_slip_m[0] < 0.03
    assert o.counted.all() and not o.start_contact.any()
    assert res.state.shape[:2] == (1, round(R.Timing().total_s / sc.model.opt.timestep))


def test_heavy_slippery_object_slips_more_under_the_same_pinch(executor):
    """Over seeded perturbations of one pinch grasp: slip = dropped, or moved > 3 mm in the hand during the hold."""
    slips = {}
    for label, mass, friction in (("light_grippy", 0.05, 1.0), ("heavy_slippery", 1.2, 0.5)):
        sc = scene("box", (0.015, 0.02, 0.04), mass, friction)
        rng = np.random.default_rng(1)
        w = np.stack(
            [
                K.top_pinch_grasp((rng.normal(0, 0.004), rng.normal(0, 0.004), 0.06), yaw=rng.normal(0, 0.1))[0]
                for _ in range(10)
            ]
        )
        o = executor.run(sc, w, H.PINCH_CLOSED).outcomes
        slips[label] = int(((~o.success) | (o.hold_trans_m > 0.003)).sum())
    assert slips["heavy_slippery"] > slips["light_grippy"] + 2, slips


def test_table_collision_flag(executor):
    sc = scene()
    w, c = K.side_power_grasp((0.0, 0.0), CAN[0], 0.095)
    low = w.copy()
    low[:, 22] -= 0.08  # same grasp 8 cm lower: the thumb and forearm hit the table
    o = executor.run(sc, np.stack([w, low]), c).outcomes
    assert list(o.table_collision) == [False, True]
    assert list(o.counted) == [True, False]  # 5.5: a grasp that touches the table is ignored, as the executor says


def test_blow_up_is_a_recorded_outcome(executor, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo writes its warning log (MUJOCO_LOG.TXT) into the working directory
    sc = scene()
    sc.model.opt.timestep = 0.002
    w, c = K.side_power_grasp((0.0, 0.0), CAN[0], 0.095)
    base = R.settled_state(sc)
    bad = base.copy()
    bad[1 + sc.object_qpos] = np.nan  # a NaN in the object position (state = time, qpos, qvel, ...)
    res = executor.run(sc, np.stack([w, w]), c, base_state=bad)
    assert list(res.outcomes.outcome) == ["unstable", "unstable"]
    assert res.outcomes.success.sum() == 0


def test_mcap_reads_back(tmp_path, executor):
    sc = scene()
    w, c = K.side_power_grasp((0.0, 0.0), CAN[0], 0.095)
    res = executor.run(sc, np.stack([w, w]), c, keep=2)
    path = tmp_path / "r.mcap"
    with McapLog(path, metadata={"test": "1"}) as log:
        RM.log_trajectories(log, sc, res, rate_hz=10)
        written = log.count
    counts = mcap_summary(path)
    assert sum(counts.values()) == written
    per_grasp = len(range(0, 3000, 50))
    assert counts["/tf"] == 2 * 2 * per_grasp and counts["/joints"] == 2 * per_grasp and counts["/grasp"] == 2
    msgs = list(read_mcap(path, ["/tf"]))
    assert len(msgs) == counts["/tf"]
    _, _, first = msgs[0]
    assert first["parent_frame_id"] == "world" and set(first["rotation"]) == {"x", "y", "z", "w"}


def test_a_ball_knocked_off_the_table_is_dropped_and_stops_on_the_floor(executor):
    """A hand sweeping through a ball near the table's edge pushes it off: outcome `dropped`, the floor stops it
    (today's failure mode: lift_gain_m of -26 m), and its motion columns stay out of averages (NaN)."""
    sc = scene("sphere", (0.033,), mass=0.06, pos_x=-0.42)
    w, c = K.side_power_grasp((-0.62, 0.0), 0.033, 0.06, back=0.3)  # a 30 cm sweep towards -x, past the edge
    o = executor.run(sc, w[None], c).outcomes.iloc[0]
    assert o.outcome == "dropped" and not o.success
    assert S.FLOOR_Z - 0.01 < o.object_min_z_m < R.Timing().drop_z
    assert np.isnan(o.lift_gain_m) and np.isnan(o.hold_slip_m) and np.isnan(o.hold_trans_m)


def _held_can(executor):
    sc = scene()
    w, c = K.side_power_grasp((0.0, 0.0), CAN[0], 0.095)
    res = executor.run(sc, w[None], c, keep=1)
    assert res.outcomes.outcome[0] == "success"
    base = R.settled_state(sc)
    return sc, R.initial_states(sc, base, w[None, 0]), res


def test_an_object_sliding_in_the_hand_during_the_hold_is_a_failure(executor):
    """5.3.3: lifted 1 m and held 2 s; a drop at any point fails.  The held can's recorded rollout, with the object
    made to slide 10 cm down through the hand during the hold: still 0.9 m up (the old criterion, half the lift at
    the start and the end of the hold, called it a success), now a failure with the slip recorded."""
    sc, init, res = _held_can(executor)
    t = R.Timing()
    n = t.steps(sc.model.opt.timestep)
    sens = res.sensordata.copy()
    ramp = np.clip((np.arange(sens.shape[1]) - n["lift_end"]) / (sens.shape[1] - 1 - n["lift_end"]), 0, 1)
    sens[0, :, SN.OBJECT_POS.start + 2] -= 0.10 * ramp
    o = R.evaluate(sc, init, res.state, sens, t).iloc[0]
    assert o.outcome == "failure" and o.lift_gain_m > 0.5
    assert 0.09 < o.hold_slip_m < 0.11 and o.hold_slip_m > t.max_hold_slip
    # a slip within the threshold still holds
    small = res.sensordata.copy()
    small[0, :, SN.OBJECT_POS.start + 2] -= 0.5 * t.max_hold_slip * ramp
    assert R.evaluate(sc, init, res.state, small, t).iloc[0].outcome == "success"


def test_losing_contact_during_the_hold_is_a_failure(executor):
    sc, init, res = _held_can(executor)
    t = R.Timing()
    sens = res.sensordata.copy()
    sens[0, -100:, SN.HAND_OBJECT] = 0  # the last 0.4 s without hand contact: the object is no longer held
    o = R.evaluate(sc, init, res.state, sens, t).iloc[0]
    assert o.outcome == "failure" and o.hold_contact_frac < 1


def test_contact_at_the_first_waypoint_is_flagged_and_not_counted(executor):
    """The hand is put at waypoint 0: a palm placed 1 cm inside the can starts in contact (the first sensordata
    row is the initial state, as a direct collision check shows)."""
    sc = scene()
    inside, c = K.side_power_grasp((0.0, 0.0), CAN[0], 0.095, gap=-0.01, back=0.0)
    clear, _ = K.side_power_grasp((0.0, 0.0), CAN[0], 0.095)
    w = np.stack([inside, clear])
    o = executor.run(sc, w, c).outcomes
    assert list(o.start_contact) == [True, False] and list(o.counted) == [False, True]
    init = R.initial_states(sc, R.settled_state(sc), w[:, 0])
    d = mujoco.MjData(sc.model)
    mujoco.mj_setState(sc.model, d, init[0], mujoco.mjtState.mjSTATE_FULLPHYSICS)
    mujoco.mj_forward(sc.model, d)
    hand, obj = set(sc.hand_geoms.tolist()), set(sc.object_geoms.tolist())
    pairs = [{int(x.geom1), int(x.geom2)} for x in d.contact[: d.ncon]]
    assert any(p & hand and p & obj for p in pairs)


def test_statistics_count_what_the_executor_counts(executor):
    """Section 5.5 on real rollouts: a grasp through the table and one placed inside the can are executed, flagged
    and left out of the success rate; the clear grasp is counted."""
    sc = scene()
    clear, c = K.side_power_grasp((0.0, 0.0), CAN[0], 0.095)
    low = clear.copy()
    low[:, 22] -= 0.08  # through the table
    inside, _ = K.side_power_grasp((0.0, 0.0), CAN[0], 0.095, gap=-0.01, back=0.0)  # starts inside the can
    o = executor.run(sc, np.stack([clear, low, inside]), c).outcomes
    assert list(o.table_collision[:2]) == [False, True] and bool(o.start_contact[2])
    assert list(o.counted) == [True, False, False]
    s = R.summarise(o)
    assert s["counted"] == 1 and s["successes"] == int(o.success[0]) and s["rollouts"] == 3
    assert s["table_collisions"] >= 1 and s["start_contacts"] >= 1
    assert s["wilson95"] == list(wilson(int(o.success[0]), 1))


def test_wilson_interval_known_answer():
    assert wilson(1, 3) == pytest.approx((0.0615, 0.7923), abs=5e-5)
    assert wilson(0, 10)[0] == 0.0 and wilson(10, 10)[1] == pytest.approx(1.0)
    assert all(np.isnan(wilson(0, 0)))
