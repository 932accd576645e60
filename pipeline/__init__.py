"""Reproducible pipeline for the thesis "Learning Deep Representations for Robotics Applications".

Part I (Chapter 3): CHOP, the Compositional Hierarchy of Parts.
Part II (Chapter 5): generative-evaluative dexterous grasping.

Every module is importable and testable without Snakemake; `workflow/` only wires them into the DAG.
"""

__version__ = "0.1.0"
