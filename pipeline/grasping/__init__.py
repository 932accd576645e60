"""Part II's grasps (thesis Chapter 5): where candidate grasps come from and, next, how they are judged.

- `candidates`: the candidate format (10 waypoints of 27 numbers, Section 5.3.3), the `random` source and scripted
  grasps with known outcomes;
- `sources`: the candidate sources by name and the generate_grasps stage body.

The generative model (Section 5.2), the evaluative networks (Section 5.3) and the paired trial (Section 5.6) go here.
"""
