"""DAG helpers for the CHOP learning stages (issue 3; `workflow/rules/chop.smk` holds only rules).

The number of layers is decided by the data (Algorithm 1): `mine_layer[dataset, layer]` is a checkpoint whose
status.json says whether a next layer was found; these helpers walk the checkpoints from layer 1 upward.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from pipeline.core.config import get


def layer_dir(results: str, dataset: str, layer: int) -> str:
    return f"{results}/chop/{dataset}/layers/layer{layer}"


def mine_inputs(results: str, wildcards) -> dict[str, str]:
    """Inputs of mining layer l: layer-1 features for l = 1, else the previous step's realisations, label
    projections and status (which records |R^1|, the width of the supports)."""
    layer = int(wildcards.layer)
    if layer == 1:
        return {"layer1": f"{results}/chop/{wildcards.dataset}/layer1.parquet"}
    prev = layer_dir(results, wildcards.dataset, layer - 1)
    return {
        "realisations": f"{prev}/realisations.parquet",
        "projections": f"{prev}/projections.parquet",
        "status": f"{prev}/status.json",
    }


def mined_layers(checkpoints: Any, dataset: str) -> list[Any]:
    """The outputs of every mining step that ran (layer 1, 2, ...), resolving the checkpoints in order."""
    outs, layer = [], 1
    while True:
        out = checkpoints.mine_layer.get(dataset=dataset, layer=str(layer)).output
        outs.append(out)
        if not json.loads(Path(out.status).read_text()).get("continue", False):
            return outs
        layer += 1


def n_layers(checkpoints: Any, dataset: str) -> int:
    """L: layer 1 plus one layer per mining step that found parts."""
    steps = mined_layers(checkpoints, dataset)
    return 1 + sum(json.loads(Path(o.status).read_text()).get("n_parts", 0) > 0 for o in steps)


def layer_files(checkpoints: Any, key: str, wildcards) -> list[str]:
    return [str(getattr(o, key)) for o in mined_layers(checkpoints, wildcards.dataset)]


def picture_files(checkpoints: Any, pattern: str, wildcards) -> list[str]:
    return [
        pattern.format(dataset=wildcards.dataset, layer=l)
        for l in range(1, n_layers(checkpoints, wildcards.dataset) + 1)
    ]


def datasets(config: Mapping[str, Any]) -> list[str]:
    """`chop.datasets` that are also prepared (order kept)."""
    prepared = set(get(config, "shapes.datasets"))
    return [d for d in get(config, "chop.datasets") if d in prepared]
