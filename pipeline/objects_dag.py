"""DAG helpers for the object stages (issue 5; `workflow/rules/objects.smk` holds only rules).

`make_objects` is a checkpoint: which objects exist (external meshes may be rejected) is known once it ran, so the
per-object decomposition jobs are requested through these input functions, which read its catalogue.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from pipeline.core.config import get


def external_inputs(config: Mapping[str, Any]) -> list[str]:
    """The external mesh CSV when one is configured (a changed CSV reruns `make_objects`)."""
    csv = get(config, "objects.external.csv")
    return [csv] if csv else []


def object_ids(checkpoints: Any) -> list[str]:
    """Every object id of the catalogue (raises Snakemake's IncompleteCheckpointException before it exists)."""
    from pipeline.objects.objectset import load_catalog

    return load_catalog(checkpoints.make_objects.get().output.table)["object_id"].tolist()


def per_object(checkpoints: Any, pattern: str) -> Callable[[Any], list[str]]:
    """An input function: `pattern` (with {object_id}) for every object of the catalogue."""

    def inputs(wildcards: Any) -> list[str]:
        return [pattern.format(object_id=oid) for oid in object_ids(checkpoints)]

    return inputs


def targets(rules: Any) -> list[str]:
    """What `all` builds from the object stages."""
    return [
        rules.make_objects.output.table,
        rules.collect_decompositions.output.table,
        rules.gallery_objects.output.png,
        rules.gallery_decompositions.output.png,
        rules.object_silhouettes.output.table,
        rules.object_silhouettes.output.large,
        rules.object_silhouettes.output.sheet,
    ]
