"""chop_eval.smk, CHOP evaluation (Sections 3.2.2, 3.4, 3.5): which datasets are inferred, retrieved and
classified, the growth and OR experiments' inputs and params."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from pipeline.core.config import get

from .chop import chop_datasets
from .common import expand, fmt, pick

__all__ = [
    "GROWTH_KEYS",
    "growth_params",
    "use_objects",
    "chop_eval_datasets",
    "growth_inputs",
    "hybrid_datasets",
    "hybrid_inputs",
    "chop_eval_targets",
]


GROWTH_KEYS = ("units", "images_per_class", "test_images", "top_parts", "object_class", "animal_class")


def growth_params(config: Mapping[str, Any]) -> dict[str, Any]:
    """The `chop_eval.growth` keys the growth script reads: all but `experiments`, which decides which jobs exist."""
    return pick(config, "chop_eval.growth", GROWTH_KEYS)


def use_objects(config: Mapping[str, Any]) -> bool:
    """`chop_eval.use_objects`, where null means: is `objects` among the prepared shape datasets?"""
    flag = get(config, "chop_eval.use_objects")
    return ("objects" in get(config, "shapes.datasets")) if flag is None else bool(flag)


def chop_eval_datasets(config: Mapping[str, Any], key: str) -> list[str]:
    """`chop_eval.<key>` datasets that are also inferred and have a learned vocabulary (order kept)."""
    inferred = set(get(config, "chop_eval.infer_datasets")) & set(chop_datasets(config))
    return [d for d in get(config, f"chop_eval.{key}") if d in inferred]


def growth_inputs(config: Mapping[str, Any], rules: Any) -> dict[str, str]:
    """The shape tables a growth / OR experiment reads: animals always, object silhouettes when used."""
    out = {"animals": fmt(rules.prepare_shapes.output.table, dataset="animals")}
    if use_objects(config):
        out["objects"] = rules.object_silhouettes.output.table
    return out


def hybrid_datasets(config: Mapping[str, Any]) -> list[str]:
    """`chop_eval.hybrid.datasets` that have a learned vocabulary (order kept)."""
    learned = set(chop_datasets(config))
    return [d for d in get(config, "chop_eval.hybrid.datasets") if d in learned]


def hybrid_inputs(config: Mapping[str, Any], rules: Any) -> dict[str, str]:
    """The Section 6.3 hybrid's inputs: each dataset's images and its vocabulary's parts and modes, keyed
    `{dataset}_images`, `{dataset}_parts`, `{dataset}_modes`."""
    out = {}
    for ds in hybrid_datasets(config):
        out[f"{ds}_images"] = fmt(rules.prepare_shapes.output.table, dataset=ds)
        out[f"{ds}_parts"] = fmt(rules.vocabulary.output.parts, dataset=ds)
        out[f"{ds}_modes"] = fmt(rules.vocabulary.output.modes, dataset=ds)
    return out


def chop_eval_targets(config: Mapping[str, Any], rules: Any) -> list[str]:
    """Inference, retrieval and classification per configured dataset, the cross-dataset classification tables,
    the inspection picture, the growth and OR experiments (which learn their own vocabularies from animals) and the
    Section 6.3 hybrid."""
    out: list[str] = []
    for rule, key in (
        (rules.infer, "infer_datasets"),
        (rules.retrieve, "retrieve_datasets"),
        (rules.classify, "classify_datasets"),
    ):
        for f in rule.output:
            out += expand(f, dataset=chop_eval_datasets(config, key))
    if chop_eval_datasets(config, "classify_datasets"):
        out += list(rules.classification_tables.output)
    ds = get(config, "chop_eval.inspect.dataset")
    if ds in chop_eval_datasets(config, "infer_datasets"):
        out += expand(rules.inspect_realisations.output.figure, dataset=ds)
    if "animals" in get(config, "shapes.datasets"):
        for f in rules.growth.output:
            out += expand(f, experiment=get(config, "chop_eval.growth.experiments"))
        out += list(rules.or_ablation.output)
    if hybrid_datasets(config):
        out += list(rules.hybrid.output)
    return out
