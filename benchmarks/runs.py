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


def parse_settings(pairs) -> dict[str, int | float | str]:
    """Command-line settings `KEY:VALUE` as a mapping; each value an int, else a float, else the text."""

    def value(text: str) -> int | float | str:
        for kind in (int, float):
            try:
                return kind(text)
            except ValueError:
                pass
        return text

    return {k: value(v) for k, v in (kv.split(":", 1) for kv in pairs)}


def run_models(run: str | Path, params) -> list:
    """GM's models for `params` (a GMParams) on a finished run: the run's own when every learning setting
    (`GM_LEARN_KEYS`) is the run's, else learned afresh from its demonstrations and their views, as the DAG's
    learn stage would with those settings."""
    from pipeline.grasping.generative import model as G
    from pipeline.grasping.generative import stages as gm_stages
    from workflow.rules.dag.generative import GM_LEARN_KEYS

    run = Path(run)
    res = run / "results" / "grasping"
    own = G.GMParams.from_config(run_config(run)["grasping"]["gm"])
    if all(getattr(params, k) == getattr(own, k) for k in GM_LEARN_KEYS):
        return gm_stages.load_models(res / "gm" / "models")
    demos, views = read_parquet(res / "demos.parquet"), read_parquet(res / "demo_views.parquet")
    return gm_stages.learn_models(demos, views, params)
