"""Part II's simulated world (thesis Sections 5.3.3 and 5.4): hand, scenes, depth sensor, grasp executor.

- `hand`: the Shadow hand on a floating wrist, waypoints, preshapes, batched forward kinematics;
- `scenes`: the scene row (SCENE_SCHEMA) as MuJoCo state: MjSpec composition, settling, initial states;
- `scene_sampling`: the random draws of scene rows (object, placement, scale, weight, friction, cameras);
- `sensors`: the contact sensors of a scene and the layout of their readings;
- `camera`: the depth sensor (intrinsics, GL and ray-cast frames), object clouds, one view end to end;
- `depth_noise`: the Kinect-style noise model and projector shadow, the calibration shift (5.4, Figure 5.9);
- `colourise`: the colourised image (depth, mean and Gaussian curvature; 5.3, Figure 5.4);
- `rollout`: the open-loop executor on `mujoco.rollout`, outcomes, MCAP trajectories;
- `scene_mcap`: a scene in Foxglove (table, support, object and hand links as `SceneUpdate` entities, the cloud,
  the depth and colourised images), for the rollouts', demonstrations' and trial's MCAP logs;
- `candidates`: the candidate format the executor takes (10 waypoints of 27 numbers, 5.3.3), the `random` source
  and scripted grasps with known outcomes;
- `views`: a view's record (camera, object cloud, colourised image) and its decoders;
- `catalog`: what a scene is built from (the object catalogue or primitive stand-ins, model files, physics);
- `stages`: the bodies of the sample_scenes, render_views and rollout stages;
- `config_problems`: this part's cross-key checks of the config (gathered by `pipeline.config`).

This floor never imports `pipeline.grasping`: the executor runs any source's candidates.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from pipeline.core.config import section


def config_problems(config: Mapping[str, Any]) -> list[str]:
    standoff = section(config, "sim.random.standoff")
    if standoff is not None and standoff[0] > standoff[1]:
        return [f"sim.random.standoff: [{standoff[0]}, {standoff[1]}] is not a (low, high) range"]
    return []
