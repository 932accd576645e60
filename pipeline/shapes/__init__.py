"""The shape datasets of Part I (thesis Sections 3.4-3.5): animals, MNIST, MNIST-Rotation, MNIST-RBI, Convex
Shapes and user folders, as images tables.

- `datasets`: building, checking, reading and combining the datasets; contact sheets
- `custom`: a user's own folder of shapes and its CSV, read and checked
- `config_problems`: this part's cross-key checks of the config (gathered by `pipeline.config`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from pipeline.core.config import section


def config_problems(config: Mapping[str, Any]) -> list[str]:
    names = section(config, "shapes.datasets")
    custom = section(config, "shapes.custom") or {}
    if names is None:
        return []
    from pipeline.shapes.datasets import DATASET_FILES

    known = {*DATASET_FILES, "convex", "objects", *custom}
    out = [
        f"shapes.datasets[{i}]: {d!r} is neither built in ({', '.join(sorted({*DATASET_FILES, 'convex', 'objects'}))})"
        " nor defined under shapes.custom"
        for i, d in enumerate(names)
        if d not in known
    ]
    if section(config, "chop_eval.use_objects") is True and "objects" not in names:
        out.append("chop_eval.use_objects: true, but `objects` is not in shapes.datasets (nothing to use)")
    return out
