"""A finished run folder as the benchmarks and diagnostics read it: its validated config, and one stage's tables
over every shard of a split (`results/grasping/<stage>/<split>/*.parquet`, shard order)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pandas as pd
import yaml

from pipeline.core.config import validate_config
from pipeline.core.formats import read_parquet


def run_config(run: str | Path) -> dict[str, Any]:
    """The run's `config.yaml`, validated (defaults filled in) as the DAG saw it."""
    return validate_config(yaml.safe_load((Path(run) / "config.yaml").read_text()))


def read_stage(run: str | Path, stage: str, split: str = "test") -> pd.DataFrame:
    """Every shard of `results/grasping/<stage>/<split>` in one table (checked reads); a clear exit if none."""
    files = sorted((Path(run) / "results" / "grasping" / stage / split).glob("*.parquet"))
    if not files:
        raise SystemExit(f"{run}: no results/grasping/{stage}/{split}/*.parquet (run the default DAG first)")
    return pd.concat([read_parquet(f) for f in files], ignore_index=True)
