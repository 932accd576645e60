"""One source of truth for Part II's defaults: every default the code holds beside pipeline/schemas/config.schema.yaml
(dataclass fields, keyword defaults of the functions the stages call with config values) equals the schema's.

The stages build these objects from the validated config (`Timing.from_config`, `SceneRanges.from_config`,
`NoiseModel.from_config`, `Intrinsics.from_config`, `HandSettings.from_config`); the code's own defaults serve
direct calls (tests, benchmarks, notebooks), so here they are held to the schema's, one case per default. A
dataclass field the config does not set is listed in FIXED with its reason, so a new field needs a decision.
"""

import dataclasses
import inspect
import math
import re

import pytest
import yaml

from pipeline.config import validate_config
from pipeline.core.config import SCHEMA_PATH, get
from pipeline.grasping.generative import sources as SRC
from pipeline.objects import classes as OC
from pipeline.objects import decompose as DEC
from pipeline.objects import external as EXT
from pipeline.objects import objectset as OS
from pipeline.objects import recipes as REC
from pipeline.sim import camera as C
from pipeline.sim import candidates as K
from pipeline.sim import colourise as COL
from pipeline.sim import depth_noise as DN
from pipeline.sim import hand as H
from pipeline.sim import rollout as R
from pipeline.sim import rollout_mcap as RM
from pipeline.sim import scene_sampling as SAMP
from pipeline.sim import scenes as S

SCHEMA_DEFAULTS = validate_config({})  # the schema's defaults and nothing else
SCHEMA = yaml.safe_load(SCHEMA_PATH.read_text())

#: dataclass -> {field: dotted config key}
DATACLASSES = {
    R.Timing: {f: f"sim.executor.{f}" for f in ("approach_s", "close_s", "lift_s", "hold_s", "lift_height",
                                                "success_fraction", "max_hold_slip", "min_hold_contact", "drop_z")},
    S.Settle: {f.name: f"sim.settle.{f.name}" for f in dataclasses.fields(S.Settle)},
    SAMP.SceneRanges: {"square": "sim.scenes.square", "scale": "sim.scenes.scale", "friction": "sim.scenes.friction",
                    "elevation_deg": "sim.scenes.elevation_deg", "distance": "sim.scenes.distance",
                    "views": "sim.views_per_scene"},
    DN.NoiseModel: {f.name: f"sim.noise.{f.name}" for f in dataclasses.fields(DN.NoiseModel)},
    C.Intrinsics: {"width": "sim.camera.width", "height": "sim.camera.height", "fovy_deg": "sim.camera.fovy_deg"},
    H.HandSettings: {"gain_scale": "sim.physics.gain_scale", "friction": "sim.physics.hand_friction"},
}  # fmt: skip
#: dataclass fields that are not configurable, and why
FIXED = {
    (SAMP.SceneRanges, "azimuth"): "Section 5.3.3: cameras all around the table, a full turn",
    (H.HandSettings, "gravcomp"): "docs/architecture.md section 6.1: gravity compensation on every hand body",
    (H.HandSettings, "weld_solref"): "docs/architecture.md section 6.1: the wrist weld's stiffness",
}

#: (function, parameter) -> dotted config key
FUNCTIONS = {
    (H.set_physics, "timestep"): "sim.physics.timestep",
    (H.set_physics, "impratio"): "sim.physics.impratio",
    (H.set_physics, "noslip_iterations"): "sim.physics.noslip_iterations",
    (H.set_physics, "iterations"): "sim.physics.iterations",
    (R.Executor.__init__, "nthread"): "sim.threads",
    (R.Executor.__init__, "chunk"): "sim.executor.chunk",
    (R.Executor.run, "check_s"): "sim.executor.check_s",
    (RM.log_trajectories, "rate_hz"): "sim.mcap.rate_hz",
    (COL.colourise, "size"): "sim.camera.image_size",
    (C.full_view, "size"): "sim.camera.image_size",
    (C.full_view, "crop"): "sim.camera.crop",
    (C.full_view, "depth_range"): "sim.camera.depth_range",
    (COL.colourise, "crop"): "sim.camera.crop",
    (COL.colourise, "depth_range"): "sim.camera.depth_range",
    (C.object_cloud, "k"): "sim.camera.normal_neighbours",
    (C.pca_normals, "k"): "sim.camera.normal_neighbours",
    (DN.calibration_shift, "sigma"): "sim.noise.calibration_sigma",
    (S.build_scene, "camera_fovy"): "sim.camera.fovy_deg",
    (K.random_candidates, "approach_distance"): "sim.random.approach_distance",
    (K.random_candidates, "direction_noise"): "sim.random.direction_noise",
    (K.random_candidates, "standoff"): "sim.random.standoff",
    (K.random_candidates, "grasp_types"): "sim.random.grasp_types",
    (SRC.generate_candidates, "source"): "sim.candidate_source",
    (REC.generate, "max_extent"): "objects.max_extent",
    (EXT.import_external, "max_extent"): "objects.max_extent",
    (EXT.import_external, "contact_tolerance"): "objects.external.contact_tolerance",
    (EXT.import_external, "max_volume_change"): "objects.external.max_volume_change",
    (EXT.robust_repair, "contact_tolerance"): "objects.external.contact_tolerance",
    (EXT.robust_repair, "max_volume_change"): "objects.external.max_volume_change",
    (OS.make_objects, "max_extent"): "objects.max_extent",
}


def _same(code, schema) -> bool:
    """Equal as numbers/strings, with the schema's YAML lists as the code's tuples."""
    if isinstance(code, (tuple, list)) or isinstance(schema, (tuple, list)):
        return isinstance(code, (tuple, list)) and isinstance(schema, (tuple, list)) and list(code) == list(schema)
    if isinstance(code, bool) or isinstance(schema, bool):
        return code is schema
    return code == schema


@pytest.mark.parametrize(
    "cls, field, key",
    [(cls, f, k) for cls, fields in DATACLASSES.items() for f, k in fields.items()],
    ids=lambda x: getattr(x, "__name__", x),
)
def test_dataclass_default_is_the_schema_default(cls, field, key):
    default = {f.name: f.default for f in dataclasses.fields(cls)}[field]
    assert _same(default, get(SCHEMA_DEFAULTS, key)), (
        f"{cls.__name__}.{field} = {default!r}, {key} = {get(SCHEMA_DEFAULTS, key)!r}"
    )


@pytest.mark.parametrize("cls", list(DATACLASSES), ids=lambda c: c.__name__)
def test_every_dataclass_field_is_configured_or_fixed(cls):
    for f in dataclasses.fields(cls):
        assert f.name in DATACLASSES[cls] or (cls, f.name) in FIXED, f"{cls.__name__}.{f.name}: schema key or FIXED?"


@pytest.mark.parametrize("cls", [R.Timing, SAMP.SceneRanges, S.Settle, DN.NoiseModel, C.Intrinsics, H.HandSettings],
                         ids=lambda c: c.__name__)  # fmt: skip
def test_from_config_of_the_schema_defaults_is_the_default_object(cls):
    sim = SCHEMA_DEFAULTS["sim"]
    section = {
        R.Timing: sim["executor"],
        SAMP.SceneRanges: {**sim["scenes"], "views": sim["views_per_scene"]},
        S.Settle: sim["settle"],
        DN.NoiseModel: sim["noise"],
        C.Intrinsics: sim["camera"],
        H.HandSettings: sim["physics"],
    }[cls]
    assert cls.from_config(section) == cls()


@pytest.mark.parametrize("fn, param, key", [(f, p, k) for (f, p), k in FUNCTIONS.items()],
                         ids=lambda x: getattr(x, "__qualname__", x))  # fmt: skip
def test_keyword_default_is_the_schema_default(fn, param, key):
    default = inspect.signature(fn).parameters[param].default
    assert _same(default, get(SCHEMA_DEFAULTS, key)), f"{fn.__qualname__}({param}={default!r}), {key}"


def test_fixed_azimuth_range_is_a_full_turn():
    assert SAMP.SceneRanges().azimuth == (0.0, 2 * math.pi)


def test_build_scene_offscreen_default_is_the_camera_size():
    default = inspect.signature(S.build_scene).parameters["offscreen"].default
    assert default == (SCHEMA_DEFAULTS["sim"]["camera"]["width"], SCHEMA_DEFAULTS["sim"]["camera"]["height"])


def test_candidate_sources_are_the_schema_enum():
    enum = SCHEMA["properties"]["sim"]["properties"]["candidate_source"]["enum"]
    assert sorted(SRC.SOURCES) == sorted(enum)


def test_object_classes_are_the_schema_counts_keys():
    assert list(SCHEMA_DEFAULTS["objects"]["counts"]) == OC.CLASSES  # same classes, in Section 5.4's order


def test_thesis_counts_are_the_thesis_profile():
    thesis = yaml.safe_load((SCHEMA_PATH.parents[2] / "profiles" / "thesis.yaml").read_text())
    assert thesis["objects"]["counts"] == OC.THESIS_COUNTS


def test_coacd_defaults_are_the_ones_the_schema_names():
    """The schema's coacd descriptions quote CoACD's own defaults ("CoACD default 0.05"): the same numbers as
    decompose.COACD_DEFAULTS, which fills the keys a config leaves out."""
    props = SCHEMA["properties"]["objects"]["properties"]["coacd"]["properties"]
    assert set(props) == set(DEC.COACD_DEFAULTS)
    quoted = 0
    for key, prop in props.items():
        m = re.search(r"CoACD default ([-\d.]+)", prop.get("description", ""))
        if m:
            assert float(m.group(1)) == DEC.COACD_DEFAULTS[key], key
            quoted += 1
    assert quoted >= 5
