"""Config validation against `pipeline/schemas/config.schema.yaml`, filling defaults.

Snakemake's own `validate` reports the whole schema on failure; here every error names the key
(`chop.rad: 'x' is not of type 'integer'`) so a typo in `--config` or a profile is obvious, and it
fails before any job runs because the Snakefile calls it at parse time.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from importlib import resources
from pathlib import Path
from typing import Any

import jsonschema
import yaml

# package data, so that an installed pipeline finds it as a checkout does
SCHEMA_PATH = Path(str(resources.files("pipeline.schemas") / "config.schema.yaml"))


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


def validate_config(
    config: dict[str, Any],
    checks: Iterable[Callable[[Mapping[str, Any]], list[str]]] = (),
    schema_path: str | Path = SCHEMA_PATH,
) -> dict[str, Any]:
    """Validate `config` in place, filling defaults; raise ConfigError naming each bad key.

    `checks`: cross-key checks, each part's own (`pipeline.config` gathers them): settings each valid alone that
    cannot work together; each returns one line per problem, starting with its key (docs/robustness.md)."""
    schema = yaml.safe_load(Path(schema_path).read_text())
    validator = _with_defaults(jsonschema.Draft202012Validator)(schema)
    errors = sorted(validator.iter_errors(config), key=lambda e: list(map(str, e.absolute_path)))
    if errors:
        lines = []
        for e in errors:
            key = _key(e)
            lines.append(f"  {key}" if key.startswith("unknown key") else f"  {key}: {e.message}")
        raise ConfigError("invalid config (pipeline/schemas/config.schema.yaml):\n" + "\n".join(lines))
    problems = [p for check in checks for p in check(config)]
    if problems:
        raise ConfigError("contradictory config settings:\n" + "\n".join(f"  {p}" for p in problems))
    return config


def schema_default(dotted: str, schema_path: str | Path = SCHEMA_PATH) -> Any:
    """The schema's `default` for one dotted key (`schema_default("chop.rad")`): for code that takes a setting as
    an argument outside the workflow (tests, scripts), so its default has one source; KeyError naming the key."""
    node: Any = yaml.safe_load(Path(schema_path).read_text())
    for part in dotted.split("."):
        node = (node.get("properties") or {}).get(part) if isinstance(node, dict) else None
        if node is None:
            raise KeyError(f"config key {dotted!r} is not in the schema")
    if "default" not in node:
        raise KeyError(f"config key {dotted!r} has no default in the schema")
    return _copy(node["default"])


def section(config: Mapping[str, Any], dotted: str) -> Any:
    """One dotted key, or None when it is absent: what a cross-key check reads."""
    try:
        return get(config, dotted)
    except KeyError:
        return None


def get(config: Mapping[str, Any], dotted: str) -> Any:
    """`get(config, "chop.rad")`: one dotted key, KeyError naming it when absent."""
    node: Any = config
    for part in dotted.split("."):
        try:
            node = node[part]
        except (KeyError, TypeError):
            raise KeyError(f"config key {dotted!r} is missing") from None
    return node
