"""Part II's grasping (thesis Chapter 5), one subpackage per section of the thesis:

- `generative` (5.2, 5.3.3 step 3): the demonstrator and its ten grasp types, surface features, the generative model
  GM (contact and configuration models, transfer, generation, the two-stage selection) and its stages;
- `evaluative` (5.3, 5.5): the training set of executed grasps, the evaluative networks EM1 and EM2, training and
  prediction;
- `evaluation` (5.5-5.6): GM against random (the Table 5.2 counterpart), the simulated evaluation (Tables 5.3-5.4,
  Figure 5.12), the paired trial and its McNemar tests (Table 5.5).

Candidates are executed by `pipeline.sim`, which never imports this package. `config_problems`: this part's
cross-key checks of the config (gathered by `pipeline.config`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from pipeline.core.config import section


def config_problems(config: Mapping[str, Any]) -> list[str]:
    """The two-stage selection spreads over the demonstrated grasp types: one demonstration per type (5.2.5);
    GM's fractions and per-pruning settings are well formed."""
    out = []
    n = section(config, "grasping.gm.n_types")
    if n is not None:
        from pipeline.grasping.generative.grasp_types import GRASP_TYPES  # imports MuJoCo: only when asked

        if int(n) != len(GRASP_TYPES):
            out.append(
                f"grasping.gm.n_types: {n} does not match the {len(GRASP_TYPES)} demonstrated grasp types "
                "(pipeline.grasping.generative.grasp_types.GRASP_TYPES, one demonstration each)"
            )
    for key, lo, hi in (("grasping.gm.prune_fraction", 0.0, 1.0), ("grasping.gm.global_fraction", 0.0, 1.0)):
        v = section(config, key)
        if v is not None and not (lo < v <= hi if key.endswith("prune_fraction") else lo <= v <= hi):
            out.append(f"{key}: {v} is not a fraction in {'(0, 1]' if key.endswith('prune_fraction') else '[0, 1]'}")
    for key in ("grasping.gm.anneal_steps", "grasping.gm.temperature"):
        v = section(config, key)
        if v is not None and len(v) != 2:
            out.append(f"{key}: needs 2 values (after the first and after the second pruning), got {len(v)}")
    return out
