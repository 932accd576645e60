"""The pipeline's config: the schema's validation (`pipeline.core.config`) with each part's cross-key checks.

This module sits above the floors (like `pipeline.reporting`): it gathers `config_problems` from each domain package,
so that `core` imports no domain code. The Snakefile and the tests validate through `validate_config` here.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pipeline import grasping, objects, shapes, sim
from pipeline.core import config as core_config

CHECKS = (objects.config_problems, shapes.config_problems, sim.config_problems, grasping.config_problems)


def validate_config(config: dict[str, Any], schema_path: str | Path = core_config.SCHEMA_PATH) -> dict[str, Any]:
    """Validate `config` in place against the schema, filling defaults, then run every part's cross-key checks;
    raise `ConfigError` naming each bad key."""
    return core_config.validate_config(config, CHECKS, schema_path)
