"""shapes.smk (Part I datasets): the files a shape dataset reads and the datasets `all` prepares."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from pipeline.core.config import get

from .common import expand

__all__ = ["shape_inputs", "shapes_targets"]


def shape_inputs(config: Mapping[str, Any], resources: str, dataset: str) -> list[str]:
    """The real files a shape dataset reads, so a changed file reruns `prepare_shapes`."""
    from pipeline.shapes.datasets import DATASET_FILES

    if dataset in DATASET_FILES:
        return [f"{resources}/{rel}" for rel in DATASET_FILES[dataset]]
    custom = get(config, "shapes.custom").get(dataset)
    if custom is None:
        raise ValueError(
            f"shape dataset {dataset!r} is neither built in ({', '.join(DATASET_FILES)}, objects) "
            "nor defined under shapes.custom"
        )
    return [custom["csv"]]


def shapes_targets(config: Mapping[str, Any], rules: Any) -> list[str]:
    """Every dataset of `shapes.datasets`: its images table and contact sheet (`objects` comes from the object
    stages, at the same paths)."""
    datasets = list(get(config, "shapes.datasets"))
    return expand(rules.prepare_shapes.output.table, dataset=datasets) + expand(
        rules.prepare_shapes.output.sheet, dataset=datasets
    )
