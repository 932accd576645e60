"""trial.smk, the paired trial (Section 5.6, Table 5.5; docs/trial.md): the methods that can run, the `trial`
and `sim` keys a shard reads, its inputs, the shards' files."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from pipeline.core.config import get

from .common import fmt, pick
from .sim import sim_object_inputs

__all__ = [
    "TRIAL_NETWORKS",
    "TRIAL_KEYS",
    "TRIAL_SIM_KEYS",
    "trial_methods",
    "trial_params",
    "trial_sim_params",
    "trial_inputs",
    "trial_shard_files",
    "trial_collect_inputs",
    "trial_targets",
]


# The trial's evaluative methods need the networks' weights: gea1 / gea2 rank only when the evaluative rules
# (`train`, workflow/rules/evaluative.smk) are in the workflow, so the trial runs with gm and random without them.
TRIAL_NETWORKS = {"gea1": "em1", "gea2": "em2", "geal": "eml"}  # geal: EM-L, only when evaluative.models has it
# The `trial` keys the shard script reads (not `shards` or `methods`, which decide which jobs and inputs exist).
TRIAL_KEYS = (
    "objects",
    "scenes_per_shard",
    "candidates_per_scene",
    "backend",
    "mcap_rate_hz",
    "executor",
    "feasibility",
)
# The `sim` keys a trial shard uses: scenes and settling, the robot camera's view, the executor; `random` only where
# learn_generative found no model (trial.run_shard falls back to the random source). Of `camera` what the reference
# view reads (stages.camera_scene: Intrinsics; stages.render_view: image size, crop, depth range, the normals'
# neighbours), not backend and gl (the trial's own `backend` decides) nor clouds (one view, always with its cloud).
TRIAL_SIM_KEYS = (
    "scenes",
    "settle",
    "physics",
    "executor",
    *(f"camera.{k}" for k in ("width", "height", "fovy_deg", "image_size", "crop", "depth_range", "normal_neighbours")),
    "noise",
    "robot_camera",
    "random",
)


def trial_methods(config: Mapping[str, Any], rules: Any) -> list[str]:
    """`trial.methods` that can run: the networks' only when their training rule exists (and GEA-L's only when
    evaluative.models has eml: the thesis's networks are trained for the trial either way)."""
    eml = "eml" in get(config, "evaluative.models")
    return [m for m in get(config, "trial.methods")
            if m not in TRIAL_NETWORKS or (rules.has("train") and (m != "geal" or eml))]  # fmt: skip


def trial_params(config: Mapping[str, Any]) -> dict[str, Any]:
    return pick(config, "trial", TRIAL_KEYS)


def trial_sim_params(config: Mapping[str, Any]) -> dict[str, Any]:
    return pick(config, "sim", TRIAL_SIM_KEYS)


def trial_inputs(config: Mapping[str, Any], rules: Any) -> dict[str, Any]:
    """A trial shard's inputs: the object set, the GM models, and the weights of each configured network (the
    objects' model files come beside them: `object_model_inputs`)."""
    out: dict[str, Any] = dict(sim_object_inputs(rules))
    if not out and rules.has("sim_primitive_objects"):
        out["catalog"] = rules.sim_primitive_objects.output.catalog
    out["gm_models"] = rules.learn_generative.output.models
    out["gm_summary"] = rules.learn_generative.output.summary
    for method in trial_methods(config, rules):
        if method in TRIAL_NETWORKS:
            out[method] = fmt(rules.train.output.weights, model=TRIAL_NETWORKS[method])
    return out


def trial_shard_files(config: Mapping[str, Any], rules: Any, key: str) -> list[str]:
    return [fmt(getattr(rules.paired_trial.output, key), shard=s) for s in range(int(get(config, "trial.shards")))]


def trial_collect_inputs(config: Mapping[str, Any], rules: Any) -> dict[str, list[str]]:
    return {k: trial_shard_files(config, rules, k) for k in ("outcomes", "views", "candidates")}


def trial_targets(config: Mapping[str, Any], rules: Any) -> list[str]:
    """The paired outcomes, the McNemar tables, the Figure 5.14 counterpart and every shard's MCAP."""
    return [*rules.collect_trial.output, *trial_shard_files(config, rules, "mcap")]
