"""The sensors of a grasping scene and the layout of their readings (thesis Section 5.3.3, Section 5.5).

`build_scene` (pipeline.sim.scenes) adds them to every scene with the hand; the executor (pipeline.sim.rollout)
reads them from `mujoco.rollout`'s sensordata: hand-table contact (the collision flag of 5.5), the hand-object
contact count and net force (the in-hand test of the success criterion, MCAP), object-table contact, and the world
poses of the palm and of the object (the object's pose relative to the palm: slip).  One row of sensordata is laid
out as the constants below say; row t holds the values of the state before step t (row 0: the initial state).
"""

from __future__ import annotations

import mujoco
import numpy as np

from pipeline.sim import hand as H

#: Columns of one sensordata row (the order the sensors are added in `add_sensors`).
HAND_TABLE = 0  # hand-table contacts found (0 or 1)
HAND_OBJECT = 1  # hand-object contacts found
NET_FORCE = slice(2, 5)  # net hand-object contact force, 3 numbers
OBJECT_TABLE = 5  # object-table contacts found
PALM_POS = slice(6, 9)  # palm body frame, world position
PALM_QUAT = slice(9, 13)  # palm body frame, world orientation (w, x, y, z)
OBJECT_POS = slice(13, 16)  # object body frame (its free joint), world position
OBJECT_QUAT = slice(16, 20)  # object body frame, world orientation
PALM_BODY = H.PREFIX + "palm"


def add_sensors(spec: mujoco.MjSpec, table: str = "table", obj: str = "obj/object") -> None:
    """Sensors the executor reads from `mujoco.rollout`'s sensordata: hand-table contacts (collision flag),
    hand-object contact count and net force, object-table contacts, palm and object poses."""
    found, force = 1, 2
    xbody, body, geom = mujoco.mjtObj.mjOBJ_XBODY, mujoco.mjtObj.mjOBJ_BODY, mujoco.mjtObj.mjOBJ_GEOM
    sens = mujoco.mjtSensor.mjSENS_CONTACT
    spec.add_sensor(
        name="hand_table",
        type=sens,
        objtype=xbody,
        objname=H.ROOT_BODY,
        reftype=geom,
        refname=table,
        intprm=[found, 0, 1],
    )
    spec.add_sensor(
        name="hand_object",
        type=sens,
        objtype=xbody,
        objname=H.ROOT_BODY,
        reftype=body,
        refname=obj,
        intprm=[found | force, 3, 1],
    )  # reduce 3 = net force
    spec.add_sensor(
        name="object_table", type=sens, objtype=body, objname=obj, reftype=geom, refname=table, intprm=[found, 0, 1]
    )
    for name, target in (("palm", PALM_BODY), ("object", obj)):
        spec.add_sensor(name=f"{name}_pos", type=mujoco.mjtSensor.mjSENS_FRAMEPOS, objtype=xbody, objname=target)
        spec.add_sensor(name=f"{name}_quat", type=mujoco.mjtSensor.mjSENS_FRAMEQUAT, objtype=xbody, objname=target)


def invalid_contacts(sens: np.ndarray, close_end: int) -> tuple[np.ndarray, np.ndarray]:
    """The two flags that leave a grasp out of the statistics (5.5), from sensordata rows (K, T, nsensordata):
    hand-table contact at any row up to the end of the closing (rows past T are simply absent, as in a rollout
    ended early), and hand-object contact with the hand placed at waypoint 0 (row 0)."""
    table = (sens[:, : close_end + 1, HAND_TABLE] > 0).any(axis=1)
    start = sens[:, 0, HAND_OBJECT] > 0
    return table, start
