"""What every family shares: rule outputs' patterns without a default-storage flag (`plain`), wildcards filled
(`fmt`, `expand`), and config slices for `params:` (`pick`)."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

from snakemake.io import expand as _expand

from pipeline.core.config import get

__all__ = ["plain", "expand", "fmt", "pick"]


#: The run's `--default-storage-prefix` when a default storage provider is set (common.smk sets it; e.g. the
#: Kubernetes profile), else None. Rule outputs are then storage-flagged; the targets and input functions of every
#: family work on the plain patterns, and Snakemake maps plain paths to the default storage again.
STORAGE_PREFIX: str | None = None


def plain(pattern: Any) -> Any:
    """A rule output's pattern without a default-storage flag (the path as the rule file writes it)."""
    obj = getattr(pattern, "flags", {}).get("storage_object")
    if obj is None:
        return pattern
    query, prefix = str(obj.query), (STORAGE_PREFIX or "").rstrip("/")
    return query[len(prefix) + 1 :] if prefix and query.startswith(prefix + "/") else query


def expand(patterns: Any, **wildcards: Any) -> list[str]:
    """snakemake.io.expand over `plain` patterns (expand refuses flagged ones)."""
    many = isinstance(patterns, (list, tuple))
    return _expand([plain(p) for p in patterns] if many else plain(patterns), **wildcards)


def fmt(pattern: Any, **wildcards: Any) -> str:
    """One rule output with its wildcards filled (`str.format` of the plain pattern)."""
    return str(plain(pattern)).format(**wildcards)


def pick(config: Mapping[str, Any], section: str, keys: Iterable[str]) -> dict[str, Any]:
    """The given keys of the config section `section`, as a nested dict; a dotted key ("physics.timestep") keeps
    one entry of a subsection. `pick(config, "sim", ["threads", "physics.timestep"])` ->
    `{"threads": 2, "physics": {"timestep": 0.004}}`."""
    out: dict[str, Any] = {}
    for key in keys:
        *parents, leaf = key.split(".")
        node = out
        for p in parents:
            node = node.setdefault(p, {})
        node[leaf] = get(config, f"{section}.{key}")
    return out
