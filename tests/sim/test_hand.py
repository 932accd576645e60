"""The floating Shadow hand: settings of docs/architecture.md section 6.1, waypoints, batched FK against MuJoCo."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # before mujoco loads: its renderer picks the GL backend then


import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from pipeline.core import transforms as T  # noqa: E402
from pipeline.sim import hand as H  # noqa: E402


@pytest.fixture(scope="module")
def model():
    return H.hand_model()


def test_model_facts(model):
    assert model.nu == 20 and model.nmocap == 1 and model.neq == 1
    assert model.nq == 7 + 24
    # gains x5, gravity compensation, stray thumb boxes off
    assert model.actuator_gainprm[0, 0] == pytest.approx(-model.actuator_biasprm[0, 1])
    assert np.all(model.body_gravcomp[H.HandFK(model).body_ids] == 1)
    for name in ("V_thbase", "V_thhub"):
        g = model.geom(H.PREFIX + name).id
        assert model.geom_contype[g] == 0 and model.geom_conaffinity[g] == 0
    assert [model.actuator(i).name for i in range(20)] == [H.PREFIX + "A_" + a for a in H.ACTUATORS]
    lo, hi = H.ctrl_range(model).T
    for pre in (H.OPEN, H.CLOSED, H.PINCH_OPEN, H.PINCH_CLOSED):
        assert np.all(pre >= lo - 1e-9) and np.all(pre <= hi + 1e-9)


def test_gain_scale():
    base = H.hand_spec(H.HandSettings(gain_scale=1.0)).compile()
    assert H.hand_model().actuator_gainprm[:, 0] == pytest.approx(5 * base.actuator_gainprm[:, 0])


def test_waypoint_layout_is_the_control_spec(model):
    w = H.waypoint([1, 2, 3], [2, 0, 0, 0], H.CLOSED)
    assert w.shape == (27,)
    assert np.allclose(w[H.POS], [1, 2, 3]) and np.allclose(w[H.QUAT], [1, 0, 0, 0])
    assert np.allclose(w[H.CTRL], H.CLOSED)
    ncontrol = mujoco.mj_stateSize(model, H.CONTROL_SPEC)
    assert ncontrol == 27
    assert np.allclose(H.from_thesis_order(H.to_thesis_order(w)), w)
    assert np.allclose(H.to_thesis_order(w)[:3], [1, 2, 3])


def test_fk_equals_mujoco(model):
    """Every body and collision geom pose equals MuJoCo's mj_kinematics on random configurations."""
    rng = np.random.default_rng(0)
    fk = H.HandFK(model)
    n = 50
    pos = rng.normal(size=(n, 3))
    quat = rng.normal(size=(n, 4))
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    rng_j = np.array([model.jnt_range[j] for j in fk.joint_ids])
    joints = rng.uniform(rng_j[:, 0], rng_j[:, 1], size=(n, 24))
    xpos, xmat = fk(pos, quat, joints)
    gpos, gmat = fk.geom_poses(xpos, xmat)
    d = mujoco.MjData(model)
    for i in range(n):
        d.qpos[:3], d.qpos[3:7], d.qpos[7:31] = pos[i], quat[i], joints[i]
        mujoco.mj_kinematics(model, d)
        assert np.allclose(d.xpos[fk.body_ids], xpos[i], atol=1e-10)
        assert np.allclose(d.xmat[fk.body_ids].reshape(-1, 3, 3), xmat[i], atol=1e-10)
        assert np.allclose(d.geom_xpos[fk.geom_ids], gpos[i], atol=1e-10)
        assert np.allclose(d.geom_xmat[fk.geom_ids].reshape(-1, 3, 3), gmat[i], atol=1e-10)
    assert len(fk.bodies) == 26 and "robot0:palm" in fk.bodies


def test_fk_is_batched_and_fast(model):
    import time

    fk = H.HandFK(model)
    joints = np.zeros((5000, 24))
    t = time.perf_counter()
    xpos, _ = fk(np.zeros((5000, 3)), np.tile([1.0, 0, 0, 0], (5000, 1)), joints)
    assert xpos.shape == (5000, 26, 3)
    assert time.perf_counter() - t < 5.0  # ~0.1 s; generous for a loaded machine


def test_wrist_from_palm_round_trip(model):
    rot = np.column_stack([[0, 1.0, 0], [0, 0, -1.0], [-1.0, 0, 0]])
    pos, quat = H.wrist_from_palm(np.array([0.1, 0.2, 0.3]), rot)
    c, r = H.palm_offset(model)
    assert np.allclose(T.quat_to_mat(quat) @ c + pos, [0.1, 0.2, 0.3])
    assert np.allclose(T.quat_to_mat(quat) @ r, rot)


def test_ctrl_to_joints_tendon_coupling():
    q = H.ctrl_to_joints(H.CLOSED)
    assert q[H.JOINTS.index("FFJ0")] == pytest.approx(min(1.571, H.TENDON_RATIO * 1.2))
    assert q[H.JOINTS.index("THJ4")] == pytest.approx(H.CLOSED[H.ACTUATORS.index("THJ4")])
