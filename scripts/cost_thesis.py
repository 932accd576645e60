#!/usr/bin/env python3
"""Project the thesis profile's cost, stage by stage, from a measured run of the default profile (docs/scale.md).

    .venv/bin/python scripts/cost_thesis.py [--run DIR] [--profile profiles/thesis.yaml] [--csv out.csv]

DIR is the working directory of a finished default run (`snakemake --cores 2 all`): its benchmarks/results/,
logs/ and results/ give each stage's throughput (units per CPU second), peak memory and bytes per unit.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from snakemake.utils import update_config  # noqa: E402

from pipeline.config import validate_config  # noqa: E402
from pipeline.reporting.scale import markdown, project  # noqa: E402


def profile(*overlays: Path) -> dict:
    """config.yaml updated by each overlay as Snakemake merges --configfile, validated (defaults filled)."""
    config = yaml.safe_load((ROOT / "config.yaml").read_text())
    for path in overlays:
        update_config(config, yaml.safe_load(path.read_text()))
    return validate_config(config)


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run", type=Path, default=ROOT, help="folder of a finished default-profile run")
    ap.add_argument("--profile", type=Path, default=ROOT / "profiles" / "thesis.yaml")
    ap.add_argument("--csv", type=Path, help="also write the table as CSV")
    args = ap.parse_args()
    table = project(profile(), profile(args.profile), args.run)
    if args.csv:
        table.to_csv(args.csv, index=False)
    print(markdown(table))
