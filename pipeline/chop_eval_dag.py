"""DAG helpers for the CHOP evaluation stages (issue 4; `workflow/rules/chop_eval.smk` holds only rules)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from pipeline.core.config import get

OBJECTS_TABLE = "shapes/objects/images.parquet"  # under results/; written by the objects stages (issue 5)


def use_objects(config: Mapping[str, Any]) -> bool:
    """`chop_eval.use_objects`, where null means: is `objects` among the prepared shape datasets?"""
    flag = get(config, "chop_eval.use_objects")
    return ("objects" in get(config, "shapes.datasets")) if flag is None else bool(flag)


def datasets(config: Mapping[str, Any], key: str) -> list[str]:
    """`chop_eval.<key>` datasets that are also inferred and have a learned vocabulary (order kept)."""
    from pipeline import chop_dag

    inferred = set(get(config, "chop_eval.infer_datasets")) & set(chop_dag.datasets(config))
    return [d for d in get(config, f"chop_eval.{key}") if d in inferred]


def growth_inputs(config: Mapping[str, Any], results: str) -> dict[str, str]:
    """The shape tables a growth / OR experiment reads: animals always, object silhouettes when used."""
    out = {"animals": f"{results}/shapes/animals/images.parquet"}
    if use_objects(config):
        out["objects"] = f"{results}/{OBJECTS_TABLE}"
    return out


def targets(config: Mapping[str, Any], outputs: Mapping[str, Any]) -> list[str]:
    """What `all` builds for issue 4; `outputs` maps stage -> the rule's (named, wildcarded) output."""
    from snakemake.io import expand

    out: list[str] = []
    for stage, key in (
        ("infer", "infer_datasets"),
        ("retrieve", "retrieve_datasets"),
        ("classify", "classify_datasets"),
    ):
        for f in outputs[stage]:
            out += expand(f, dataset=datasets(config, key))
    if datasets(config, "classify_datasets"):
        out += list(outputs["classification_tables"])
    ds = get(config, "chop_eval.inspect.dataset")
    if ds in datasets(config, "infer_datasets"):
        out += expand(outputs["inspect"].figure, dataset=ds)
    if "animals" in get(config, "shapes.datasets"):  # growth and OR learn their own vocabularies from animals
        for f in outputs["growth"]:
            out += expand(f, experiment=get(config, "chop_eval.growth.experiments"))
        out += list(outputs["or_ablation"])
    return out
