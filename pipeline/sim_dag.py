"""DAG helpers for the simulation stages (issue 6; `workflow/rules/sim.smk` holds only rules)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from pipeline.core.config import get

SPLITS = ("train", "test")


def object_inputs(rules: Any, results: str) -> dict[str, str]:
    """The object set's files a scene needs: the catalogue and, as a 'every model.xml exists' token, the
    objects stage's aggregate decomposition table (docs/objects.md).  Empty when the objects rules are absent."""
    try:
        catalog, models = rules.make_objects.output.table, rules.collect_decompositions.output.table
    except Exception:  # snakemake raises WorkflowError for an unknown rule
        return {}
    return {"catalog": catalog, "models": models}


def shards(config: Mapping[str, Any]) -> list[tuple[str, int]]:
    """(split, shard) pairs of the active profile."""
    counts = get(config, "sim.shards")
    return [(split, i) for split in SPLITS for i in range(int(counts[split]))]


def targets(config: Mapping[str, Any], rules: Any) -> list[str]:
    """Everything `all` builds from the simulation stages: rollouts (+ MCAP) and the view pictures."""
    out: list[str] = []
    for split, shard in shards(config):
        wc = {"split": split, "shard": shard}
        out += [rules.rollout.output.table.format(**wc), rules.rollout.output.mcap.format(**wc)]
        if shard == 0:
            out += [rules.render_views.output.colourised.format(**wc), rules.render_views.output.cameras.format(**wc)]
    return out
