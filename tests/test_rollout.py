"""The open-loop executor: a scripted power grasp lifts a can and fails 20 cm away; a heavy low-friction object
slips more than a light high-friction one under the same pinch (Figure 5.11's effect); blow-ups are recorded as
`unstable`; table collisions are flagged; MCAP trajectories read back."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # before mujoco loads: its renderer picks the GL backend then


import numpy as np  # noqa: E402
import pytest  # noqa: E402

from pipeline.core.io import McapLog, mcap_summary, read_mcap  # noqa: E402
from pipeline.grasping import candidates as K  # noqa: E402
from pipeline.sim import hand as H  # noqa: E402
from pipeline.sim import rollout as R  # noqa: E402
from pipeline.sim import scenes as S  # noqa: E402

CAN = (0.033, 0.06)


def scene(kind="can", size=CAN, mass=0.3, friction=0.8):
    row = dict(
        scene_id="t",
        placement="upright_turn",
        scale=1.0,
        mass_kg=mass,
        friction=friction,
        pos_x=0.0,
        pos_y=0.0,
        quat=[1, 0, 0, 0],
    )
    return S.build_scene(row, S.primitive_object_xml(kind, size))


@pytest.fixture(scope="module")
def executor():
    with R.Executor(nthread=2) as ex:
        yield ex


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
        R.log_trajectories(log, sc, res, rate_hz=10)
        written = log.count
    counts = mcap_summary(path)
    assert sum(counts.values()) == written
    per_grasp = len(range(0, 3000, 50))
    assert counts["/tf"] == 2 * 2 * per_grasp and counts["/joints"] == 2 * per_grasp and counts["/grasp"] == 2
    msgs = list(read_mcap(path, ["/tf"]))
    assert len(msgs) == counts["/tf"]
    _, _, first = msgs[0]
    assert first["parent_frame_id"] == "world" and set(first["rotation"]) == {"x", "y", "z", "w"}
