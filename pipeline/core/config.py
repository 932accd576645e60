"""Config validation against `workflow/schemas/config.schema.yaml`, filling defaults.

Snakemake's own `validate` reports the whole schema on failure; here every error names the key
(`chop.rad: 'x' is not of type 'integer'`) so a typo in `--config` or a profile is obvious, and it
fails before any job runs because the Snakefile calls it at parse time.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import jsonschema
import yaml

SCHEMA_PATH = Path(__file__).resolve().parents[2] / "workflow" / "schemas" / "config.schema.yaml"


class ConfigError(ValueError):
    """The config does not match the schema; the message names every offending key."""


def _with_defaults(validator_class: type) -> type:
    """A validator that fills `default`s of object properties before validating them."""
    validate_props = validator_class.VALIDATORS["properties"]

    def set_defaults(validator, properties, instance, schema):
        if isinstance(instance, dict):
            for key, sub in properties.items():
                if isinstance(sub, dict) and "default" in sub and key not in instance:
                    instance[key] = _copy(sub["default"])
                elif isinstance(sub, dict) and sub.get("type") == "object" and key not in instance:
                    instance[key] = {}  # so nested defaults fill in too
        yield from validate_props(validator, properties, instance, schema)

    return jsonschema.validators.extend(validator_class, {"properties": set_defaults})


def _copy(value: Any) -> Any:
    return yaml.safe_load(yaml.safe_dump(value))


def _key(error: jsonschema.ValidationError) -> str:
    path = ".".join(str(p) for p in error.absolute_path)
    if error.validator == "additionalProperties":
        extra = sorted(set(error.instance) - set(error.schema.get("properties", {})))
        names = ", ".join((f"{path}.{e}" if path else e) for e in extra)
        return f"unknown key {names}"
    return path or "(top level)"


def validate_config(config: dict[str, Any], schema_path: str | Path = SCHEMA_PATH) -> dict[str, Any]:
    """Validate `config` in place, filling defaults; raise ConfigError naming each bad key."""
    schema = yaml.safe_load(Path(schema_path).read_text())
    validator = _with_defaults(jsonschema.Draft202012Validator)(schema)
    errors = sorted(validator.iter_errors(config), key=lambda e: list(map(str, e.absolute_path)))
    if errors:
        lines = []
        for e in errors:
            key = _key(e)
            lines.append(f"  {key}" if key.startswith("unknown key") else f"  {key}: {e.message}")
        raise ConfigError("invalid config (workflow/schemas/config.schema.yaml):\n" + "\n".join(lines))
    problems = cross_key_problems(config)
    if problems:
        raise ConfigError("contradictory config settings:\n" + "\n".join(f"  {p}" for p in problems))
    return config


# ----------------------------------------------------------------------------------------------
# Cross-key checks: settings each valid on their own that cannot work together (docs/robustness.md)
# ----------------------------------------------------------------------------------------------
def _section(config: Mapping[str, Any], dotted: str) -> Any:
    try:
        return get(config, dotted)
    except KeyError:
        return None


def _check_object_split(config: Mapping[str, Any]) -> list[str]:
    """A positive test fraction must hold out at least one object. (That every class keeps a training object
    holds by construction: `pipeline.objects.objectset.test_counts` keeps one per class, tested there.) The rule
    is test_counts' own, inlined so that parsing the Snakefile does not import trimesh."""
    counts, frac = _section(config, "objects.counts"), _section(config, "objects.test_fraction")
    if not isinstance(counts, Mapping) or not frac:
        return []
    total = sum(counts.values())
    if not total:
        return []
    if not any(n >= 2 for n in counts.values()):
        return [
            f"objects.test_fraction: {frac} holds out no object: no class of objects.counts has the 2 objects it "
            "needs (one stays in training); raise a count to 2 or set the fraction to 0"
        ]
    if round(total * frac) == 0:
        return [f"objects.test_fraction: {frac} of {total} objects rounds to no test object; raise it or set it to 0"]
    return []


def _check_grasp_types(config: Mapping[str, Any]) -> list[str]:
    """The two-stage selection spreads over the demonstrated grasp types: one demonstration per type (5.2.5)."""
    n = _section(config, "grasping.gm.n_types")
    if n is None:
        return []
    from pipeline.grasping.grasp_types import GRASP_TYPES

    if int(n) != len(GRASP_TYPES):
        return [
            f"grasping.gm.n_types: {n} does not match the {len(GRASP_TYPES)} demonstrated grasp types "
            "(pipeline.grasping.grasp_types.GRASP_TYPES, one demonstration each)"
        ]
    return []


def _check_shape_datasets(config: Mapping[str, Any]) -> list[str]:
    names = _section(config, "shapes.datasets")
    custom = _section(config, "shapes.custom") or {}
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
    if _section(config, "chop_eval.use_objects") is True and "objects" not in names:
        out.append("chop_eval.use_objects: true, but `objects` is not in shapes.datasets (nothing to use)")
    return out


def _check_ranges(config: Mapping[str, Any]) -> list[str]:
    out = []
    standoff = _section(config, "sim.random.standoff")
    if standoff is not None and standoff[0] > standoff[1]:
        out.append(f"sim.random.standoff: [{standoff[0]}, {standoff[1]}] is not a (low, high) range")
    for key, lo, hi in (("grasping.gm.prune_fraction", 0.0, 1.0), ("grasping.gm.global_fraction", 0.0, 1.0)):
        v = _section(config, key)
        if v is not None and not (lo < v <= hi if key.endswith("prune_fraction") else lo <= v <= hi):
            out.append(f"{key}: {v} is not a fraction in {'(0, 1]' if key.endswith('prune_fraction') else '[0, 1]'}")
    for key in ("grasping.gm.anneal_steps", "grasping.gm.temperature"):
        v = _section(config, key)
        if v is not None and len(v) != 2:
            out.append(f"{key}: needs 2 values (after the first and after the second pruning), got {len(v)}")
    return out


CROSS_KEY_CHECKS = (_check_object_split, _check_grasp_types, _check_shape_datasets, _check_ranges)


def cross_key_problems(config: Mapping[str, Any]) -> list[str]:
    """What `CROSS_KEY_CHECKS` find in a schema-valid config: one line per problem, starting with its key."""
    return [p for check in CROSS_KEY_CHECKS for p in check(config)]


def get(config: Mapping[str, Any], dotted: str) -> Any:
    """`get(config, "chop.rad")`: one dotted key, KeyError naming it when absent."""
    node: Any = config
    for part in dotted.split("."):
        try:
            node = node[part]
        except (KeyError, TypeError):
            raise KeyError(f"config key {dotted!r} is missing") from None
    return node
