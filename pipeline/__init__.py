"""Reproducible pipeline for the thesis "Learning Deep Representations for Robotics Applications".

Part I (Chapter 3): CHOP, the Compositional Hierarchy of Parts.
Part II (Chapter 5): generative-evaluative dexterous grasping.

Every module is importable and testable without Snakemake; `workflow/` only wires them into the DAG.
"""

import os

__version__ = "0.1.0"

# A headless GL default before any pipeline module loads mujoco (its renderer picks a backend at import);
# MUJOCO_GL=osmesa overrides.
os.environ.setdefault("MUJOCO_GL", "egl")
