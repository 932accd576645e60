"""The `grasping` config section and the code's defaults are one: every GMParams and DemoConfig field is a key of
grasping.gm / grasping.demonstrate with the same default (as tests/sim/test_sim_defaults.py does for `sim`), and the
profiles' overlays name only real keys."""

import dataclasses

import pytest
import yaml

from pipeline.config import validate_config
from pipeline.core.config import SCHEMA_PATH
from pipeline.grasping.generative import demonstration as DEMO
from pipeline.grasping.generative import model as G

SCHEMA_DEFAULTS = validate_config({})
SCHEMA = yaml.safe_load(SCHEMA_PATH.read_text())
SECTIONS = {G.GMParams: "gm", DEMO.DemoConfig: "demonstrate"}
ROOT = SCHEMA_PATH.parents[2]


def _same(code, schema) -> bool:
    if isinstance(code, (tuple, list)) or isinstance(schema, (tuple, list)):
        return isinstance(code, (tuple, list)) and isinstance(schema, (tuple, list)) and list(code) == list(schema)
    if isinstance(code, bool) or isinstance(schema, bool):
        return code is schema
    return code == schema


@pytest.mark.parametrize(
    "cls, field",
    [(cls, f.name) for cls in SECTIONS for f in dataclasses.fields(cls)],
    ids=lambda x: getattr(x, "__name__", x),
)
def test_field_default_is_the_schema_default(cls, field):
    default = {f.name: f.default for f in dataclasses.fields(cls)}[field]
    section = SCHEMA_DEFAULTS["grasping"][SECTIONS[cls]]
    assert field in section, f"grasping.{SECTIONS[cls]}.{field} is not in the schema"
    assert _same(default, section[field]), f"{cls.__name__}.{field} = {default!r}, schema {section[field]!r}"


@pytest.mark.parametrize("cls", list(SECTIONS), ids=lambda c: c.__name__)
def test_schema_keys_are_the_fields_and_described(cls):
    props = SCHEMA["properties"]["grasping"]["properties"][SECTIONS[cls]]["properties"]
    assert set(props) == {f.name for f in dataclasses.fields(cls)}
    assert all(p.get("description") and "default" in p and "type" in p for p in props.values())


@pytest.mark.parametrize("cls", list(SECTIONS), ids=lambda c: c.__name__)
def test_from_config_of_the_schema_defaults_is_the_default_object(cls):
    assert cls.from_config(SCHEMA_DEFAULTS["grasping"][SECTIONS[cls]]) == cls()


@pytest.mark.parametrize("profile", ["config.yaml", "profiles/smoke.yaml", "profiles/thesis.yaml"])
def test_profile_overlays_build_the_objects(profile):
    cfg = validate_config(yaml.safe_load((ROOT / profile).read_text()))["grasping"]
    G.GMParams.from_config(cfg["gm"])
    DEMO.DemoConfig.from_config(cfg["demonstrate"])
