"""How the grasps are judged (thesis Sections 5.5-5.6).

- `generative`: GM against the random source per class, the Table 5.2 counterpart; `counted` and `wilson`;
- `simulated`: the simulated evaluation of GEA1/GEA2 against GM (Tables 5.3-5.4, Figure 5.12, top-grasp success);
- `trial`: the paired trial on held-out objects, each method's top grasp on identical scenes (5.6);
- `feasibility`: the trial's kinematic filter of candidates the robot could not perform safely (5.6);
- `trial_methods`: the trial's methods (Table 5.5's names and pairs) and how each ranks a scene's candidates;
- `paired_outcomes`: the trial's outcomes collected: the paired table McNemar reads, the disagreements, Figure 5.14;
- `mcnemar`: the 2 x 2 tables and two-tailed McNemar tests of Table 5.5, and their power.

The thesis's published values are handed in by the workflow (`pipeline.reporting.thesis_values`).
"""
