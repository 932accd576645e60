"""One source of truth for the CHOP learning defaults (Section 3.4): every field of `pipeline.chop.layers.Params`
against the `chop` section of pipeline/schemas/config.schema.yaml, as the validated config fills it in."""

from dataclasses import fields

import pytest

from pipeline.chop.layers import Params
from pipeline.config import validate_config

CONFIG = validate_config({})["chop"]  # an empty config: the schema's defaults, as every stage sees them
FIELDS = {f.name: f.default for f in fields(Params)}
WORKFLOW_ONLY = {"datasets"}  # which vocabularies `all` learns: not a learning parameter
DERIVED = {"seed"}  # each stage derives it from the top-level `seed` (pipeline.core.seeds.derive_seed)


@pytest.mark.parametrize("name", sorted((set(CONFIG) - WORKFLOW_ONLY) | (set(FIELDS) - DERIVED)))
def test_params_default_is_the_schema_default(name):
    assert name in FIELDS, f"chop.{name} is in the schema but no field of Params"
    assert name in CONFIG, f"Params.{name} has no default in the chop section of the schema"
    assert FIELDS[name] == CONFIG[name] and type(FIELDS[name]) is type(CONFIG[name]), (FIELDS[name], CONFIG[name])
