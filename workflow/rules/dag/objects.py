"""objects.smk, the object set (Section 5.4): the external meshes `make_objects` reads and the per-object jobs
requested from its catalogue (a checkpoint)."""

from __future__ import annotations

import functools
import os
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from pipeline.core.config import get

from .common import fmt

__all__ = [
    "external_inputs",
    "object_ids",
    "catalog_value",
    "per_object",
    "per_split_object",
    "split_digest",
    "objects_targets",
]


# `make_objects` is a checkpoint: which objects exist (external meshes may be rejected) is known once it ran, so the
# per-object decomposition jobs are requested through input functions that read its catalogue.


def external_inputs(config: Mapping[str, Any]) -> list[str]:
    """The external mesh CSV when one is configured and every mesh file it names that exists (a changed CSV or
    mesh reruns `make_objects`; a missing or unreadable one is its recorded rejection, not a missing input)."""
    csv = get(config, "objects.external.csv")
    if not csv:
        return []
    try:
        from pipeline.objects.external import read_external_csv

        files = read_external_csv(csv)["file"]
    except (OSError, ValueError):  # make_objects reports it
        return [csv]
    folder = Path(get(config, "objects.external.folder") or ".")
    return [csv, *sorted({str(folder / f) for f in files if f and (folder / f).is_file()})]


def _catalog(path: str) -> Any:
    """The object catalogue, read (and its seal checked) once per version of the file in this process: every
    per-object input and params function asks for it while the DAG is built."""
    st = os.stat(path)
    return _catalog_version(str(path), st.st_mtime_ns, st.st_size)


@functools.lru_cache(maxsize=4)
def _catalog_version(path: str, mtime_ns: int, size: int) -> Any:
    from pipeline.objects.objectset import load_catalog

    return load_catalog(path)


def object_ids(checkpoints: Any) -> list[str]:
    """Every object id of the catalogue (raises Snakemake's IncompleteCheckpointException before it exists)."""
    return _catalog(checkpoints.make_objects.get().output.table)["object_id"].tolist()


def catalog_value(checkpoints: Any, column: str) -> Callable[[Any], str]:
    """A params function: the catalogue's `column` for the job's object, "" while the catalogue does not exist.

    Snakemake records params and reruns a job whose params changed, so `decompose_mesh`'s `mesh_sha256` reruns
    exactly the objects whose mesh changed although its (ancient) bundle input is rewritten with every catalogue.
    """
    from snakemake.exceptions import IncompleteCheckpointException

    def value(wildcards: Any) -> str:
        try:
            table = checkpoints.make_objects.get().output.table
        except IncompleteCheckpointException:  # asked for before make_objects ran: the job is planned again after
            return ""
        cat = _catalog(table)
        hit = cat.loc[cat["object_id"] == wildcards.object_id, column]
        return str(hit.iloc[0]) if len(hit) else ""

    return value


def per_object(checkpoints: Any, pattern: str) -> Callable[[Any], list[str]]:
    """An input function: `pattern` (with {object_id}) for every object of the catalogue."""

    def inputs(wildcards: Any) -> list[str]:
        return [fmt(pattern, object_id=oid) for oid in object_ids(checkpoints)]

    return inputs


def _split_rows(checkpoints: Any, split: str) -> Any:
    cat = _catalog(checkpoints.make_objects.get().output.table)
    return cat[cat["split"] == split].sort_values("object_id")


def per_split_object(checkpoints: Any, pattern: str, split: str | None = None) -> Callable[[Any], list[str]]:
    """An input function: `pattern` (with {object_id}) for every object of one split (`split`, else the job's
    {split} wildcard): a scene stage declares only the models it can place."""

    def inputs(wildcards: Any) -> list[str]:
        rows = _split_rows(checkpoints, split or wildcards.split)
        return [fmt(pattern, object_id=oid) for oid in rows["object_id"]]

    return inputs


def split_digest(checkpoints: Any, split: str | None = None) -> Callable[[Any], str]:
    """A params function: SHA-256 of the catalogue rows of one split (`split`, else the job's {split} wildcard),
    "" while the catalogue does not exist. With the catalogue an ancient input, a scene stage reruns when its own
    split's objects change (added, removed, edited), never for the other split's (docs/objects.md, "Reruns")."""
    import hashlib

    from snakemake.exceptions import IncompleteCheckpointException

    def value(wildcards: Any) -> str:
        try:
            rows = _split_rows(checkpoints, split or wildcards.split)
        except IncompleteCheckpointException:  # planned again once make_objects ran
            return ""
        return hashlib.sha256(rows.to_csv(index=False).encode()).hexdigest()

    return value


def objects_targets(config: Mapping[str, Any], rules: Any) -> list[str]:
    """The catalogue, the decompositions, both galleries and the `objects` silhouette dataset."""
    return [
        rules.make_objects.output.table,
        rules.collect_decompositions.output.table,
        rules.gallery_objects.output.png,
        rules.gallery_objects.output.imported,
        rules.gallery_decompositions.output.png,
        rules.object_silhouettes.output.table,
        rules.object_silhouettes.output.large,
        rules.object_silhouettes.output.sheet,
    ]
