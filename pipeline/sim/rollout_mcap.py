"""Executed grasps as MCAP trajectories (thesis Section 5.3.3's rollouts, for Foxglove): /tf, /joints, /contacts,
/grasp, and the scene itself through `pipeline.sim.scene_mcap`.  A grasp that ended early (`pipeline.sim.early_exit`)
is logged whole up to where it ended."""

from __future__ import annotations

import numpy as np

from pipeline.core.mcap import FRAME_TRANSFORM_SCHEMA, foxglove_time, frame_transform
from pipeline.sim import hand as H
from pipeline.sim import rollout as R
from pipeline.sim import scene_mcap as SM
from pipeline.sim.scenes import Scene
from pipeline.sim.sensors import HAND_OBJECT, HAND_TABLE, NET_FORCE, OBJECT_TABLE

JOINTS_SCHEMA = {
    "title": "pipeline.JointState",
    "type": "object",
    "properties": {
        "timestamp": {"type": "object"},
        "name": {"type": "array", "items": {"type": "string"}},
        "position": {"type": "array", "items": {"type": "number"}},
    },
}
CONTACTS_SCHEMA = {
    "title": "pipeline.Contacts",
    "type": "object",
    "properties": {
        "timestamp": {"type": "object"},
        "hand_object": {"type": "integer"},
        "hand_table": {"type": "integer"},
        "object_table": {"type": "integer"},
        "net_force": {"type": "array", "items": {"type": "number"}},
    },
}
GRASP_SCHEMA = {
    "title": "pipeline.Grasp",
    "type": "object",
    "properties": {"scene_id": {"type": "string"}, "candidate_id": {"type": "integer"}, "outcome": {"type": "string"}},
}


def log_trajectories(
    log, scene: Scene, result: R.RolloutResult, t0_ns: int = 0, rate_hz: float = 20.0, gap_s: float = 1.0
) -> int:
    """Append the kept trajectories of `result` to an open `pipeline.core.mcap.McapLog`, one grasp after another on the
    timeline; returns the log time after the last one.  Topics: /tf (Foxglove FrameTransform: world->wrist,
    world->object, world->wrist_target), /joints, /contacts, /grasp, and the scene itself (pipeline.sim.scene_mcap:
    /scene entities at each grasp's start, /hand_tf link frames at every logged step)."""
    if result.state is None:
        return t0_ns
    m = scene.model
    lay = R.state_layout(m)
    log.channel("/tf", "foxglove.FrameTransform", FRAME_TRANSFORM_SCHEMA)
    log.channel("/joints", "pipeline.JointState", JOINTS_SCHEMA)
    log.channel("/contacts", "pipeline.Contacts", CONTACTS_SCHEMA)
    log.channel("/grasp", "pipeline.Grasp", GRASP_SCHEMA)
    hq = lay["qpos"].start + int(m.jnt_qposadr[m.joint(H.ROOT_JOINT).id])
    oq = lay["qpos"].start + scene.object_qpos
    jq = lay["qpos"].start + np.array([m.jnt_qposadr[m.joint(H.PREFIX + j).id] for j in H.JOINTS])
    step = max(1, int(round(1.0 / (rate_hz * result.timestep))))
    hand_frames = SM.HandFrames(scene)
    SM.register(log)
    t = t0_ns
    for k in range(len(result.state)):
        st, se = result.state[k], result.sensordata[k]
        row = result.outcomes.iloc[k]
        log.write(
            "/grasp",
            t,
            {
                "scene_id": str(row["scene_id"]),
                "candidate_id": int(row["candidate_id"]),
                "outcome": str(row["outcome"]),
            },
        )
        SM.log_scene(log, scene, t, scene_id=row["scene_id"], candidate_id=int(row["candidate_id"]))
        for i in range(0, len(st), step):
            ts = t + int(i * result.timestep * 1e9)
            s, sv = np.nan_to_num(st[i]), np.nan_to_num(se[i])
            log.write("/tf", ts, frame_transform(ts, "world", "wrist", s[hq : hq + 3], s[hq + 3 : hq + 7]))
            log.write("/tf", ts, frame_transform(ts, "world", "object", s[oq : oq + 3], s[oq + 3 : oq + 7]))
            log.write("/joints", ts, {"timestamp": foxglove_time(ts), "name": H.JOINTS, "position": s[jq]})
            log.write("/hand_tf", ts, hand_frames.message(s[lay["qpos"]], ts))
            log.write(
                "/contacts",
                ts,
                {
                    "timestamp": foxglove_time(ts),
                    "hand_table": int(sv[HAND_TABLE]),
                    "hand_object": int(sv[HAND_OBJECT]),
                    "net_force": sv[NET_FORCE],
                    "object_table": int(sv[OBJECT_TABLE]),
                },
            )
        t += int((len(st) * result.timestep + gap_s) * 1e9)
    return t
