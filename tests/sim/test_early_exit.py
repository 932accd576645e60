"""Early exit (pipeline.sim.early_exit): a grasp ends once 5.3.3's success rule can no longer change its outcome.
On real rollouts of a primitive can the outcomes, the counting flags and where the object lies equal the full-length
run's; a miss ends at the closing (`empty_hand`), a held can runs to the end; a knocked-off ball is still `dropped`
and lies on the floor; a blow-up ends as `unstable`; the MCAP log holds an ended grasp up to its end; the
decision's parts give known answers on synthetic sensor rows; the config switch turns it off."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from pipeline.core.mcap import McapLog, mcap_summary  # noqa: E402
from pipeline.sim import candidates as K  # noqa: E402
from pipeline.sim import early_exit as EE  # noqa: E402
from pipeline.sim import rollout as R  # noqa: E402
from pipeline.sim import rollout_mcap as RM  # noqa: E402
from pipeline.sim import scenes as S  # noqa: E402
from pipeline.sim import sensors as SN  # noqa: E402
from tests.helpers.scenes import primitive_scene  # noqa: E402

CAN = (0.033, 0.06)
DECIDED = ["outcome", "success", "counted", "table_collision", "start_contact"]


@pytest.fixture(scope="module")
def can_runs(executor):
    """A held can, two misses (20 cm beside it, and through the table), a grasp placed inside it: full and early."""
    sc = primitive_scene("can", CAN)
    here, c = K.side_power_grasp((0.0, 0.0), CAN[0], 0.095)
    away, _ = K.side_power_grasp((0.2, 0.0), CAN[0], 0.095)
    low = here.copy()
    low[:, 22] -= 0.08  # through the table
    inside, _ = K.side_power_grasp((0.0, 0.0), CAN[0], 0.095, gap=-0.01, back=0.0)
    w = np.stack([here, away, low, inside])
    full = executor.run(sc, w, c, keep=4)
    early = executor.run(sc, w, c, keep=4, early_exit=True, check_s=0.25)
    return sc, full, early


def test_early_exit_keeps_every_outcome_and_flag(can_runs):
    _, full, early = can_runs
    f, e = full.outcomes, early.outcomes
    assert f.outcome[0] == "success" and f.outcome[1] == "failure"
    assert (f[DECIDED].to_numpy() == e[DECIDED].to_numpy()).all()
    # where the object lies and what it touched stay the full run's (it does not move after the end)
    assert e.lift_gain_m.to_numpy() == pytest.approx(f.lift_gain_m.to_numpy(), abs=2e-3)
    assert e.object_min_z_m.to_numpy() == pytest.approx(f.object_min_z_m.to_numpy(), abs=2e-3)
    assert e.hold_contact_frac.to_numpy() == pytest.approx(f.hold_contact_frac.to_numpy())
    assert list(e.contacts_end) == list(f.contacts_end) and list(e.contacts_end[1:3]) == [0, 0]
    # the closing's record: the same in both runs; the held can is touched and barely moved, the miss untouched
    assert list(e.contacts_close) == list(f.contacts_close) and f.contacts_close[0] > 0 == f.contacts_close[1]
    for col in ("approach_push_m", "close_push_m"):
        assert e[col].to_numpy() == pytest.approx(f[col].to_numpy(), abs=1e-6)
    assert f.close_push_m[0] < 0.01 and f.close_push_m[1] == pytest.approx(0.0, abs=1e-4)
    assert e.lift_end_gain_m.to_numpy() == pytest.approx(f.lift_end_gain_m.to_numpy(), abs=2e-3)
    assert f.lift_end_gain_m[0] > 0.9 > f.lift_end_gain_m[1]


def test_a_miss_ends_at_the_closing_and_a_held_can_runs_its_length(can_runs):
    sc, full, early = can_runs
    e = early.outcomes
    total = R.Timing().total_s
    closing = R.Timing().approach_s + R.Timing().close_s
    assert e.ended[0] == "" and e.sim_s[0] == pytest.approx(total)
    assert e.ended[1] == "empty_hand" and closing < e.sim_s[1] < closing + 0.3
    assert set(full.outcomes.ended) == {""} and full.outcomes.sim_s.to_numpy() == pytest.approx([total] * 4)
    assert set(e.ended) <= set(EE.EXIT_REASONS)
    # the palm-relative columns are not measured after the end, the held can's are
    assert np.isnan(e.hold_slip_m[1]) and np.isfinite(e.hold_slip_m[0])
    # kept trajectories: as long as each grasp ran; the held can's is the full run's to within the solver's warm start
    n = [len(s) for s in early.state]
    assert n[0] == full.state.shape[1] and n[1] == round(e.sim_s[1] / sc.model.opt.timestep)
    assert np.abs(early.state[0][-1] - full.state[0, -1]).max() < 1e-3


def test_an_ended_grasp_is_logged_up_to_its_end(tmp_path, can_runs):
    sc, _, early = can_runs
    path = tmp_path / "e.mcap"
    with McapLog(path) as log:
        RM.log_trajectories(log, sc, early, rate_hz=10)
    per_grasp = [len(range(0, len(s), 25)) for s in early.state]  # 10 Hz at 4 ms
    counts = mcap_summary(path)
    assert counts["/joints"] == sum(per_grasp) and counts["/grasp"] == 4
    assert per_grasp[1] < per_grasp[0]


def test_a_knocked_off_ball_is_still_dropped_and_lies_on_the_floor(executor):
    sc = primitive_scene("sphere", (0.033,), mass=0.06, pos=(-0.42, 0.0))
    w, c = K.side_power_grasp((-0.62, 0.0), 0.033, 0.06, back=0.3)
    full = executor.run(sc, w[None], c).outcomes.iloc[0]
    early = executor.run(sc, w[None], c, early_exit=True).outcomes.iloc[0]
    assert full.outcome == early.outcome == "dropped"
    assert S.FLOOR_Z - 0.01 < early.object_min_z_m < R.Timing().drop_z
    assert early.object_min_z_m == pytest.approx(full.object_min_z_m, abs=2e-3)  # (it rolls on: no early end)


def test_a_blow_up_ends_as_unstable(executor, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo's warning log
    sc = primitive_scene("can", CAN)
    w, c = K.side_power_grasp((0.0, 0.0), CAN[0], 0.095)
    bad = R.settled_state(sc).copy()
    bad[1 + sc.object_qpos] = np.nan
    o = executor.run(sc, np.stack([w, w]), c, base_state=bad, early_exit=True).outcomes
    assert list(o.outcome) == ["unstable", "unstable"] and list(o.ended) == ["unstable", "unstable"]
    assert not o.counted.any() and (o.sim_s < R.Timing().total_s).all()


def _rows(k=3, window=25, nsens=SN.OBJECT_QUAT.stop):
    w = np.zeros((k, window, nsens))
    w[:, :, SN.OBJECT_POS.start + 2] = 0.03  # standing on the table
    return w


def test_at_rest_out_of_hand_known_answers():
    dt, need, z0 = 0.004, 0.9, np.zeros(3)
    still = np.zeros((3, 6))
    w = _rows()
    assert EE.at_rest_out_of_hand(w, still, z0, need, dt).all()
    touching = w.copy()
    touching[1, -1, SN.HAND_OBJECT] = 2  # in the hand at the last row
    rolling = w.copy()
    rolling[2, :, SN.OBJECT_POS.start] = np.linspace(0, 0.005, 25)  # 5 mm in 0.1 s: 5 cm/s
    assert list(EE.at_rest_out_of_hand(touching, still, z0, need, dt)) == [True, False, True]
    assert list(EE.at_rest_out_of_hand(rolling, still, z0, need, dt)) == [True, True, False]
    spinning = still.copy()
    spinning[0, 3:] = [0, 0.5, 0]  # starting to tip: the frame has barely moved
    assert list(EE.at_rest_out_of_hand(w, spinning, z0, need, dt)) == [False, True, True]
    high = w.copy()
    high[:, :, SN.OBJECT_POS.start + 2] = 0.95  # at the success height (on the hand's top, say): not decided
    assert not EE.at_rest_out_of_hand(high, still, z0, need, dt).any()


def test_reasons_and_ended_columns_known_answers():
    steps = {"approach": 5, "close_end": 10, "lift_end": 20, "hold": 10}
    nsens = SN.OBJECT_QUAT.stop
    sens = np.zeros((3, 30, nsens))
    sens[1, 10, SN.HAND_OBJECT] = 1  # in the hand at the closing, then lost
    sens[2, 5:25, SN.HAND_OBJECT] = 1  # held until 5 steps into the hold...
    sens[2, 20, SN.OBJECT_POS.start + 2] = 0.95  # ...lifted to the success height at the end of the lift
    sens[0, 3, SN.HAND_TABLE] = 1  # touched the table before the closing
    sens[0, 10, SN.OBJECT_POS.start] = 0.02  # pushed 2 cm while the fingers closed
    z0 = np.zeros(3)
    assert list(EE.reason(sens, 15, steps, z0, 0.9)) == ["empty_hand", "not_lifted", "not_lifted"]
    why = EE.reason(sens, 28, steps, z0, 0.9)
    assert list(why) == ["empty_hand", "not_lifted", "lost_in_hold"]
    last_z = np.array([0.0, -0.7, 0.02])
    sens[1, 27, SN.OBJECT_POS.start + 2] = -0.7  # fell off the table
    cols = EE.ended_columns(sens, last_z, 28, z0, np.zeros(3, bool), why, steps, drop_z=-0.1, dt=0.1)
    assert list(cols.outcome) == ["failure", "dropped", "failure"]
    assert list(cols.table_collision) == [True, False, False] and list(cols.counted) == [False, True, True]
    assert cols.hold_contact_frac.to_numpy() == pytest.approx([0.0, 0.0, 0.5])  # 5 of the hold's 10 steps
    assert np.isnan(cols.lift_gain_m[1]) and cols.lift_gain_m[2] == pytest.approx(0.02)
    assert cols.sim_s.to_numpy() == pytest.approx([2.8] * 3) and not cols.success.any()
    assert list(cols.contacts_close) == [0, 1, 1] and cols.close_push_m.to_numpy() == pytest.approx([0.02, 0, 0])
    assert cols.approach_push_m.to_numpy() == pytest.approx([0, 0, 0])
    assert np.isnan(cols.lift_end_gain_m[1]) and cols.lift_end_gain_m[2] == pytest.approx(0.95)


def test_the_config_switch_turns_it_off():
    assert R.exit_settings({"early_exit": False, "check_s": 0.5}) == {"early_exit": False, "check_s": 0.5}
    from pipeline.config import validate_config

    assert R.exit_settings(validate_config({})["sim"]["executor"]) == {"early_exit": True, "check_s": 0.25}


def test_segment_unstable_sees_a_reset_across_segments():
    state = np.zeros((2, 3, 5))
    state[:, :, 0] = [[1.0, 1.1, 1.2], [0.1, 0.2, 0.3]]  # the second restarted its clock: MuJoCo's reset
    sens = np.zeros((2, 3, 4))
    flags = EE.segment_unstable(state, sens, slice(3, 5), np.array([0.9, 0.9]))
    assert list(flags) == [False, True]
    state[0, 1, 4] = 1e4  # an absurd velocity
    assert list(EE.segment_unstable(state, sens, slice(3, 5), np.array([0.9, 0.0]))) == [True, False]
