"""Config validation: defaults fill in, wrong keys and types fail naming the key, before any job runs."""

import copy

import pytest
import yaml

from pipeline.config import validate_config
from pipeline.core.config import ConfigError, get, schema_default
from tests.conftest import ROOT, run_snakemake

PROFILES = [None, "profiles/smoke.yaml", "profiles/thesis.yaml", "profiles/mnist_rot_thesis.yaml"]


def default_config():
    return yaml.safe_load((ROOT / "config.yaml").read_text())


def test_default_config_validates_and_fills_defaults():
    cfg = validate_config({})
    assert cfg["seed"] == 20190101
    assert cfg["shapes"]["image_size"] == 28
    assert cfg["shapes"]["sizes"]["mnist_rot"] == {"train": 1200, "test": 2000}
    assert get(validate_config(default_config()), "shapes.image_size") == 28


@pytest.mark.parametrize("profile", PROFILES[1:])
def test_profiles_validate(profile):
    from snakemake.utils import update_config

    cfg = default_config()
    update_config(cfg, yaml.safe_load((ROOT / profile).read_text()))
    validate_config(cfg)


def test_unknown_key_is_named():
    cfg = default_config()
    cfg["shapes"]["imagesize"] = 28
    with pytest.raises(ConfigError, match=r"unknown key shapes\.imagesize"):
        validate_config(cfg)


def test_wrong_type_is_named():
    cfg = copy.deepcopy(default_config())
    cfg["shapes"]["image_size"] = "big"
    with pytest.raises(ConfigError, match=r"shapes\.image_size: 'big' is not of type 'integer'"):
        validate_config(cfg)


def test_get_names_missing_key():
    with pytest.raises(KeyError, match="a.b"):
        get({"a": {}}, "a.b")


def test_schema_default_is_what_validation_fills(tmp_path):
    filled = validate_config({})
    for key in ("objects.external.contact_tolerance", "objects.external.max_volume_change", "chop.rad"):
        assert schema_default(key) == get(filled, key)
    with pytest.raises(KeyError, match="chop.nope"):
        schema_default("chop.nope")
    schema = tmp_path / "schema.yaml"
    schema.write_text("properties: {a: {type: object, properties: {b: {type: integer}}}}")
    with pytest.raises(KeyError, match="a.b' has no default"):
        schema_default("a.b", schema)


@pytest.mark.dag
def test_cli_rejects_bad_key_before_any_job(tmp_path):
    proc = run_snakemake("-n", "--cores", "1", "--config", "seed=notanumber", cwd=tmp_path, check=False)
    assert proc.returncode != 0
    assert "seed: 'notanumber' is not of type 'integer'" in proc.stdout + proc.stderr
    bad = tmp_path / "bad.yaml"
    bad.write_text("shapes:\n  sizes:\n    mnist: {train: 10, tset: 5}\n")
    proc = run_snakemake("-n", "--cores", "1", "--configfile", str(bad), cwd=tmp_path, check=False)
    assert proc.returncode != 0
    assert "unknown key shapes.sizes.mnist.tset" in proc.stdout + proc.stderr
    assert not (tmp_path / "results").exists()


@pytest.mark.parametrize("key, value", [("contact_tolerance", -0.001), ("max_volume_change", 0)])
def test_external_repair_bound_out_of_range_is_named(key, value):
    cfg = copy.deepcopy(default_config())
    cfg["objects"]["external"][key] = value
    with pytest.raises(ConfigError, match=rf"objects\.external\.{key}"):
        validate_config(cfg)
