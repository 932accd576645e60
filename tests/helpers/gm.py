"""Small fixtures for GM's tests and benchmark: a scripted grasp demonstrated in simulation and recorded as a
`Demonstration` (hand poses along the approach, the measured configuration at the grip), and single-view object
clouds of primitive scenes with their surface features.  (The `demonstrate` stage records demonstrations of its
own; this is the minimal version of that recording on primitives.)"""

from __future__ import annotations

import numpy as np

from pipeline.grasping.generative.model import Demonstration
from pipeline.grasping.generative.surface import SurfaceCloud, surface_features
from pipeline.sim import hand as H
from pipeline.sim import rollout as R
from pipeline.sim import scenes as S
from tests.helpers.scenes import primitive_scene  # noqa: F401 (the one scene fixture, used through this module)


def record_demonstration(
    scene: S.Scene,
    waypoints: np.ndarray,
    close_ctrl: np.ndarray,
    executor: R.Executor,
    grasp_type: str,
    timing: R.Timing | None = None,
) -> tuple[Demonstration, bool]:
    """Run a scripted grasp; record its approach and the hand measured at the end of the closing phase.
    Returns the demonstration and whether the grasp succeeded (lifted and held)."""
    timing = timing or R.Timing()
    res = executor.run(scene, waypoints[None], close_ctrl, timing, keep=1)
    m = scene.model
    step = int(round((timing.approach_s + timing.close_s) / m.opt.timestep)) - 1
    qpos = res.state[0, step, 1 : 1 + m.nq]
    adr = int(m.jnt_qposadr[m.joint(H.ROOT_JOINT).id])
    joints = np.array([qpos[m.jnt_qposadr[m.joint(H.PREFIX + j).id]] for j in H.JOINTS])
    demo = Demonstration(
        grasp_type=grasp_type,
        approach=np.asarray(waypoints, float),
        grip_joints=joints,
        grip_pos=qpos[adr : adr + 3].copy(),
        grip_quat=qpos[adr + 3 : adr + 7].copy(),
        close_ctrl=np.asarray(close_ctrl, float),
    )
    return demo, bool(res.outcomes.success.iloc[0])


def view_cloud(
    scene: S.Scene,
    eye,
    target=(0.0, 0.0, 0.05),
    rng: np.random.Generator | None = None,
    noise: bool = True,
    backend: str = "ray",
    calibration_sigma: float = 0.0,
) -> SurfaceCloud:
    """The object's cloud from one depth view with surface features (normals towards the sensor): Kinect-style
    depth noise unless `noise` is False; Figure 5.9's calibration shift only when `calibration_sigma` > 0 (it
    displaces the whole cloud by ~N(0, 4 mm) per axis, i.e. the grasp by as much).  `scene` without the hand."""
    from pipeline.sim import camera as C
    from pipeline.sim import depth_noise as DN

    rng = rng or np.random.default_rng(0)
    model = DN.NoiseModel(calibration_sigma=calibration_sigma) if noise else DN.NoiseModel(enabled=False)
    with C.DepthCamera(scene, C.Intrinsics(), backend) as cam:
        cam.set_state(scene.model.qpos0.copy())
        frame = cam.frame(np.asarray(eye, float), np.asarray(target, float))
        depth = cam.noisy(frame, rng, model)
        cloud = C.object_cloud(cam, frame, depth, rng, model)
    return surface_features(cloud["points"].astype(float), eye=np.asarray(eye, float))


#: the can of the GM unit tests (radius, half-height, m) and the views its models are learned from
CAN = (0.033, 0.06)
CAN_VIEWS = ((0.55, 0.25, 0.45), (0.4, -0.5, 0.5))


def can_models_and_larger_cloud(executor, n_views: int = 2):
    """GM models of a side power grasp of the can (one per view of CAN_VIEWS[:n_views]) and the cloud of a 10 %
    larger can from another side: the transfer setting of the staged and compiled-kernel tests."""
    from pipeline.grasping.generative.model import learn_model
    from pipeline.sim import candidates as K

    w, c = K.side_power_grasp((0.0, 0.0), CAN[0], 0.095)
    d, ok = record_demonstration(primitive_scene("can", CAN), w, c, executor, "power_wrap")
    assert ok
    scene = primitive_scene("can", CAN, with_hand=False)
    models = [
        learn_model(d, view_cloud(scene, eye, rng=np.random.default_rng(i)), view=i, model_id=f"pw-v{i}")
        for i, eye in enumerate(CAN_VIEWS[:n_views])
    ]
    big = primitive_scene("can", (CAN[0] * 1.1, CAN[1] * 1.1), with_hand=False)
    return models, view_cloud(big, (0.45, -0.35, 0.5), rng=np.random.default_rng(5))
