"""Reproducible pipeline for the thesis "Learning Deep Representations for Robotics Applications".

Part I (Chapter 3): CHOP, the Compositional Hierarchy of Parts.
Part II (Chapter 5): generative-evaluative dexterous grasping.

The package is built in floors; a subpackage imports only what its floor's rule allows (docs/architecture.md
section 1.1):

- `core`: the ground floor every stage shares (seeds, atomic writes, seals, formats, MCAP, `Stage`, config
  validation, tables, transforms); it imports no domain package;
- Part I: `shapes` (the shape datasets, 3.4-3.5), `chop` (learning and inference, 3.1-3.3), `experiments` (3.4-3.5);
- Part II: `objects` (the 3D object set, 5.4), `sim` (hand, scenes, depth sensor, executor; 5.3.3, 5.4),
  `grasping` (`generative` 5.2, `evaluative` 5.3, `evaluation` 5.5-5.6);
- top: `reporting` (report, the thesis's values, projected cost) and `config` (the schema's validation with each
  part's cross-key checks); the schema itself is package data, `schemas/config.schema.yaml`.

Every module is importable and testable without Snakemake; `workflow/` only wires them into the DAG.
"""

import os

__version__ = "0.1.0"

# A headless GL default before any pipeline module loads mujoco (its renderer picks a backend at import);
# MUJOCO_GL=osmesa overrides.
os.environ.setdefault("MUJOCO_GL", "egl")
