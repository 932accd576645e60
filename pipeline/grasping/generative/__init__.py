"""The generative model GM (thesis Section 5.2, Kopicki et al.) and the demonstrations it learns from.

- The demonstrator (5.2.1, 5.2.2, 5.2.5, Figure 5.3): `grasp_types` (the ten grasp types, index 0-9),
  `grasp_strategy` (a type's parameters -> waypoints), `demonstration` (the budgeted search in simulation),
  `demo_recording` (what a demonstration records), `demo_views` (its 7 views, Figure 5.3, MCAP).
- The model: `surface` (Eq. 5.1-5.2 surface features), `hand_geometry` (the link surfaces and collision spheres the
  model measures against), `model` (contact models Eq. 5.3-5.4, configuration model Eq. 5.5-5.6, learning and
  storage), `transfer` (query densities, Eq. 5.7; its compiled draw `jit_transfer`), `objective` (the collision
  field and the batched Eq. 5.8 objective; its compiled kernels `jit`), `generation` (seeding, annealing and
  pruning for Eq. 5.8, the two-stage selection of 5.2.5), `staged` (the likelihood bounds that skip work),
  `support` (the table along the executed path).
- Stages: `stages` (the learn/generate stage bodies), `sources` (the candidate sources by name, `gm` and `random`).
"""
