"""chop.smk, CHOP learning (Sections 3.1-3.3, Algorithm 1): the learning params, the learned datasets, and the
walk over the `mine_layer` checkpoints (the data decides the number of layers)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from pipeline.core.config import get

from .common import expand, fmt

__all__ = [
    "CHOP_DAG_KEYS",
    "CHOP_UNREAD_KEYS",
    "chop_params",
    "chop_datasets",
    "mine_inputs",
    "mined_layers",
    "n_layers",
    "layer_files",
    "vocabulary_figures",
    "chop_targets",
]


# The number of layers is decided by the data: `mine_layer[dataset, layer]` is a checkpoint whose status.json says
# whether a next layer was found; the functions below walk the checkpoints from layer 1 upward.

CHOP_DAG_KEYS = ("datasets",)  # keys of `chop` that decide which jobs exist, not what a job computes


#: Fields of pipeline.chop.layers.Params a rule's code never reads, left out of its `chop` param (its Params gives
#: them their defaults, unread): mine_layer starts from the layer-1 table, so it reads no layer-1 feature key
#: (pipeline.chop.features.LAYER1_KEYS) but theta (the layer-1 projections); or_ablation sets or_grouping itself,
#: off then on (pipeline.experiments.or_ablation.run).
CHOP_UNREAD_KEYS = {
    "mine_layer": ("filter_size", "filter_sigma", "nms_radius", "threshold"),
    "or_ablation": ("or_grouping",),
}


def chop_params(config: Mapping[str, Any], rule: str | None = None) -> dict[str, Any]:
    """The `chop` keys the learning scripts read: they build `pipeline.chop.layers.Params.from_dict`, which takes
    every learning parameter, so everything but `datasets` (adding a dataset must not rerun the others), and but
    CHOP_UNREAD_KEYS[rule]. extract_features and vocabulary record every field in their tables' metadata; growth
    learns whole vocabularies from images."""
    skip = (*CHOP_DAG_KEYS, *CHOP_UNREAD_KEYS.get(rule, ()))
    return {k: v for k, v in get(config, "chop").items() if k not in skip}


def chop_datasets(config: Mapping[str, Any]) -> list[str]:
    """`chop.datasets` that are also prepared (order kept)."""
    prepared = set(get(config, "shapes.datasets"))
    return [d for d in get(config, "chop.datasets") if d in prepared]


def mine_inputs(rules: Any, wildcards: Any) -> dict[str, str]:
    """Inputs of mining layer l: layer-1 features for l = 1, else the previous step's realisations, label
    projections and status (which records |R^1|, the width of the supports)."""
    layer = int(wildcards.layer)
    if layer == 1:
        return {"layer1": fmt(rules.extract_features.output.table, dataset=wildcards.dataset)}
    prev = rules.mine_layer.output
    return {
        key: fmt(getattr(prev, key), dataset=wildcards.dataset, layer=layer - 1)
        for key in ("realisations", "projections", "status")
    }


def _status(path: str) -> dict[str, Any]:
    """A mining step's status.json, its seal checked (imported here: pipeline.core.formats is heavy for DAG start-up)."""
    from pipeline.core.formats import read_json

    return read_json(path)


def mined_layers(checkpoints: Any, dataset: str) -> list[Any]:
    """The outputs of every mining step that ran (layer 1, 2, ...), resolving the checkpoints in order."""
    outs, layer = [], 1
    while True:
        out = checkpoints.mine_layer.get(dataset=dataset, layer=str(layer)).output
        outs.append(out)
        if not _status(out.status).get("continue", False):
            return outs
        layer += 1


def n_layers(checkpoints: Any, dataset: str) -> int:
    """L: layer 1 plus one layer per mining step that found parts."""
    steps = mined_layers(checkpoints, dataset)
    return 1 + sum(_status(o.status).get("n_parts", 0) > 0 for o in steps)


def layer_files(checkpoints: Any, key: str, wildcards: Any) -> list[str]:
    """Output `key` of every mining step of the dataset (an input function of `vocabulary`)."""
    return [str(getattr(o, key)) for o in mined_layers(checkpoints, wildcards.dataset)]


def vocabulary_figures(checkpoints: Any, rules: Any, wildcards: Any) -> list[str]:
    """One `draw_vocabulary_layer` figure per layer of the dataset's vocabulary (Figure 3.1)."""
    figure = rules.draw_vocabulary_layer.output.figure
    return [
        fmt(figure, dataset=wildcards.dataset, layer=layer)
        for layer in range(1, n_layers(checkpoints, wildcards.dataset) + 1)
    ]


def chop_targets(config: Mapping[str, Any], rules: Any) -> list[str]:
    """Every learned vocabulary: its parts table and the index of its pictures."""
    return expand(
        [rules.vocabulary.output.parts, rules.vocabulary_pictures.output.index],
        dataset=chop_datasets(config),
    )
