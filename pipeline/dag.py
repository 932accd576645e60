"""Helpers the rule files call while building the DAG (kept here so `.smk` files hold only rules)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from pipeline.core.config import get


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
