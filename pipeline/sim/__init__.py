"""Part II's simulated world (thesis Sections 5.3.3 and 5.4): hand, scenes, depth sensor, grasp executor.

- `hand`: the Shadow hand on a floating wrist, waypoints, preshapes, batched forward kinematics;
- `scenes`: scene sampling (object, placement, scale, weight, friction, cameras) and MjSpec composition;
- `sensors`: the contact sensors of a scene and the layout of their readings;
- `camera`: the Kinect-style depth sensor, object clouds, the colourised image (Figures 5.4, 5.8, 5.9);
- `rollout`: the open-loop executor on `mujoco.rollout`, outcomes, MCAP trajectories;
- `stages`: the bodies of the sample_scenes, render_views and rollout stages.
"""
