"""Part II's grasps (thesis Chapter 5): where candidate grasps come from and, next, how they are judged.

- `candidates`: the candidate format (10 waypoints of 27 numbers, Section 5.3.3), the `random` source and scripted
  grasps with known outcomes; `sources`: the candidate sources by name (`gm`, `random`) and the stage body.
- The demonstrator (Sections 5.2.1, 5.2.2, 5.2.5, Figure 5.3): `grasp_types` (THE ten grasp types, index 0-9),
  `grasp_strategy` (a type's parameters -> waypoints), `demonstration` (the budgeted search in simulation),
  `demo_recording` (what a demonstration records), `demo_views` (its 7 views, Figure 5.3, MCAP).
- The generative model GM (Section 5.2): `surface` (Eq. 5.1-5.2 surface features), `generative` (contact models Eq.
  5.3-5.4, configuration model Eq. 5.5-5.6, storage), `generation` (transfer Eq. 5.7, generation Eq. 5.8, the
  two-stage selection of 5.2.5), `gm_stages` (the learn/generate stage bodies), `gm_testing` (test fixtures).
- `evaluation` (the Table 5.2 counterpart, Section 5.5) and `thesis_values` (the thesis's published numbers).

The evaluative networks (Section 5.3) and the paired trial (Section 5.6) go here next.
"""
