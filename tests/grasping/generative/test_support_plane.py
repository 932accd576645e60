"""GM's table check over the whole path (pipeline.grasping.generative.support): the hand's lowest point against
MuJoCo's own geom poses, and a known answer for a candidate 1 mm into the table and 1 mm above it."""

import mujoco
import numpy as np
import pytest

from pipeline.config import validate_config
from pipeline.core.config import ConfigError
from pipeline.grasping.generative import generation as GN
from pipeline.grasping.generative import model as G
from pipeline.grasping.generative import support as SP
from pipeline.grasping.generative.hand_geometry import hand_geometry
from pipeline.sim import candidates as K
from pipeline.sim import hand as H

DOWN = np.array([0.0, 1.0, 0.0, 0.0])  # fingers pointing down: a fingertip capsule is the lowest point


def _true_lowest(geo, pos, quat, ctrl) -> float:
    """The lowest point of the hand's collision capsules and boxes, from MuJoCo's kinematics (not HandFK)."""
    fk = geo.fk
    m = fk.model
    d = mujoco.MjData(m)
    root = m.body(H.ROOT_BODY).jntadr[0]
    a = m.jnt_qposadr[root]
    d.qpos[a : a + 3], d.qpos[a + 3 : a + 7] = pos, quat
    d.qpos[m.jnt_qposadr[fk.joint_ids]] = H.ctrl_to_joints(ctrl[None])[0]
    mujoco.mj_kinematics(m, d)
    low = []
    for g in fk.geom_ids:
        z, rot, size = d.geom_xpos[g][2], d.geom_xmat[g].reshape(3, 3), m.geom_size[g]
        if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_CAPSULE:
            low.append(z - abs(rot[2, 2]) * size[1] - size[0])
        elif m.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX:
            low.append(z - np.abs(rot[2]) @ size)
    return float(min(low))


@pytest.fixture(scope="module")
def geo():
    return hand_geometry()


def test_lowest_sphere_is_mujocos_lowest_point(geo):
    pos, ctrl = np.array([0.0, 0.0, 0.6]), H.OPEN.copy()
    got = SP.lowest_sphere(geo, pos[None], DOWN[None], ctrl[None])[0]
    assert got == pytest.approx(_true_lowest(geo, pos, DOWN, ctrl), abs=1e-6)


def test_candidate_into_the_table_is_rejected_one_just_above_is_not(geo):
    ctrl = H.OPEN.copy()
    truth = _true_lowest(geo, np.zeros(3), DOWN, ctrl)  # the lowest point with the wrist at the origin
    params = G.GMParams()
    assert params.table_check == "path"
    out = {}
    for name, gap in (("into", -0.001), ("above", 0.001)):
        w = np.zeros((1, K.NWAYPOINTS, H.NWAYPOINT))
        w[..., H.CTRL], w[..., H.QUAT] = ctrl, DOWN
        w[..., H.POS] = [0.0, 0.0, gap - truth]
        w[0, :-1, H.POS.start + 2] += np.linspace(
            0.2, 0.02, K.NWAYPOINTS - 1
        )  # approach from above, lowest at the grip
        out[name] = GN.path_clearance(geo, w, ctrl[None], params)[0]
    assert out["into"] == pytest.approx(-0.001, abs=1e-6) and out["into"] < params.table_clearance
    assert out["above"] == pytest.approx(0.001, abs=1e-6) and out["above"] >= params.table_clearance
    assert GN.selectable(
        np.array([False, False, True]), np.array([out["into"], out["above"], 1.0]), params
    ).tolist() == [
        False,
        True,
        False,
    ]
    # the old behaviour does not look (its table term is the objective's), and an unknown check is named
    assert np.isinf(GN.path_clearance(geo, w, ctrl[None], G.GMParams(table_check="grip"))[0])
    with pytest.raises(ValueError, match="table_check"):
        GN.path_clearance(geo, w, ctrl[None], G.GMParams(table_check="nowhere"))


def test_an_approach_waypoint_in_the_table_is_caught(geo):
    w = np.zeros((1, K.NWAYPOINTS, H.NWAYPOINT))
    w[..., H.QUAT] = DOWN
    w[..., H.POS] = [0.0, 0.0, 0.6]
    w[0, 4, H.POS.start + 2] = 0.2  # fingers about 30 cm into the table halfway along the approach
    assert SP.support_clearance(geo, w, H.OPEN[None]) < -0.05
    assert SP.support_clearance(geo, w[:, [0, -1]].repeat(5, axis=1), H.OPEN[None]) > 0.05


def test_table_check_config_errors_name_the_key():
    gm = validate_config({})["grasping"]["gm"]
    assert (gm["table_check"], gm["table_clearance"]) == (G.GMParams().table_check, G.GMParams().table_clearance)
    with pytest.raises(ConfigError, match=r"grasping\.gm\.table_check"):
        validate_config({"grasping": {"gm": {"table_check": "nowhere"}}})
    with pytest.raises(ConfigError, match=r"grasping\.gm\.table_clearance"):
        validate_config({"grasping": {"gm": {"table_clearance": "high"}}})
