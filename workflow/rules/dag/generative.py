"""generative.smk, the generative model GM (Sections 5.2, 5.5): the `grasping` and `sim` keys of the
demonstrator and GM's stages, generate_grasps' inputs per candidate source, the random baseline and the Table 5.2
counterpart."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from pipeline.core.config import get

from .common import fmt, pick
from .sim import sim_params, sim_shards

__all__ = [
    "GRASPING_KEYS",
    "GRASPING_SIM_KEYS",
    "EXECUTOR_TIMING_KEYS",
    "grasping_params",
    "grasping_sim_params",
    "GM_LEARN_KEYS",
    "GM_GENERATE_KEYS",
    "GM_KEYS",
    "gm_params",
    "candidate_params",
    "candidate_sim_params",
    "candidate_inputs",
    "baseline_enabled",
    "evaluate_generative_inputs",
    "failure_inputs",
    "generative_targets",
]


#: The fields of pipeline.sim.rollout.Timing, which Timing.from_config reads from `sim.executor` (every key but chunk
#: and the early-exit switch: the demonstrator runs every grasp its full length, it measures the whole hold).
EXECUTOR_TIMING_KEYS = (
    "approach_s",
    "close_s",
    "lift_s",
    "hold_s",
    "lift_height",
    "success_fraction",
    "max_hold_slip",
    "min_hold_contact",
    "drop_z",
)
# The `grasping` keys each script reads; the `sim` keys the demonstrator shares with the rollouts and views.
GRASPING_KEYS = {
    # the script: DemoConfig.from_config(demonstrate), the demo views' depth backend
    "demonstrate": ("demonstrate", "demo_backend"),
    # demo_check.check_demonstrations: the trials and their pose noise
    "demo_check": ("demo_check",),
}
GRASPING_SIM_KEYS = {
    # demonstration.demonstrate: physics_kwargs + HandSettings (physics), Timing (the executor's keys but chunk: the
    # demonstrator's rollout executor keeps its default chunk); demo_views.render_views: Intrinsics (camera width,
    # height, fovy_deg), NoiseModel (noise), the normal neighbours (camera)
    "demonstrate": (
        "physics",
        *(f"executor.{k}" for k in EXECUTOR_TIMING_KEYS),
        *(f"camera.{k}" for k in ("width", "height", "fovy_deg", "normal_neighbours")),
        "noise",
    ),
    # demo_check: the demonstrator's physics and timing (its rollouts re-run as it ran them)
    "demo_check": ("physics", *(f"executor.{k}" for k in EXECUTOR_TIMING_KEYS)),
}

# The `grasping.gm` keys (fields of pipeline.grasping.generative.model.GMParams, in its order) each GM stage reads:
# its script builds GMParams.from_config(gm), which gives the fields left out their defaults, never read by that
# stage. tests/workflow/test_dag_functions_grasping.py finds the fields the code reads and compares.

# stages.learn_models: the views' surface features (feature_radius); model.learn_contacts (Eq. 5.3-5.4, the
# 5.2.5 normal filter) and model.learn_config (Eq. 5.5-5.6)
GM_LEARN_KEYS = (
    "feature_radius",
    "contact_delta",
    "contact_lambda",
    "normal_filter_deg",
    "min_contact_points",
    "feature_bandwidth_floor",
    "feature_scott",
    "grip_relation",
    "config_kernels",
    "config_beta",
    "config_bandwidth",
)

# stages.generate_gm: the reference cloud's surface features (feature_radius); generation.generate and what it
# calls: query densities (Eq. 5.7), seeds, annealing and objective (Eq. 5.8), collisions, waypoints, selection
GM_GENERATE_KEYS = (
    "feature_radius",
    "config_bandwidth",
    "squeeze_rad",
    "squeeze_min_travel",
    "squeeze_joints",
    "grip_waypoint",
    "query_kernels",
    "query_sampler",
    "match_proposals",
    "match_cutoff",
    "match_retries",
    "bandwidth_doublings",
    "spin_exponent",
    "flat_curvature",
    "position_bandwidth",
    "orientation_concentration",
    "position_cutoff",
    "orientation_cutoff_deg",
    "density_neighbours",
    "density_bound",
    "missing_contact_log",
    "contact_normalise",
    "n_seeds",
    "prune_fraction",
    "anneal_steps",
    "temperature",
    "step_translation",
    "step_rotation_concentration",
    "step_joints",
    "neighbour_refresh",
    "neighbour_list",
    "kernels",
    "threads",
    "collision_exponent",
    "collision_weight",
    "table_weight",
    "free_space_depth",
    "collision_voxel",
    "collision_margin",
    "surface_lateral",
    "sweep_fractions",
    "sweep_inflation",
    "sweep_weight_gain",
    "table_drop",
    "table_check",
    "table_clearance",
    "n_types",
    "global_fraction",
)
GM_KEYS = {
    "learn_generative": GM_LEARN_KEYS,
    "generate_grasps": GM_GENERATE_KEYS,  # the gm source (candidate_params)
    "paired_trial": GM_GENERATE_KEYS,  # trial.run_shard generates with stages.generate_gm too
}


def grasping_params(config: Mapping[str, Any], rule: str) -> dict[str, Any]:
    """The `grasping` keys of GRASPING_KEYS[rule]."""
    return pick(config, "grasping", GRASPING_KEYS[rule])


def grasping_sim_params(config: Mapping[str, Any], rule: str) -> dict[str, Any]:
    """The `sim` keys of GRASPING_SIM_KEYS[rule]."""
    return pick(config, "sim", GRASPING_SIM_KEYS[rule])


def gm_params(config: Mapping[str, Any], rule: str) -> dict[str, Any]:
    """The `grasping.gm` keys of GM_KEYS[rule], the rule's `gm` param (the mapping its GMParams is built from)."""
    return pick(config, "grasping.gm", GM_KEYS[rule])


def candidate_params(config: Mapping[str, Any]) -> dict[str, Any]:
    """generate_grasps' `gm` param: GM's generation parameters for the `gm` source, nothing for `random` (so a GM
    setting does not rerun random candidates)."""
    return gm_params(config, "generate_grasps") if get(config, "sim.candidate_source") == "gm" else {}


def candidate_sim_params(config: Mapping[str, Any]) -> dict[str, Any]:
    """generate_grasps' `sim` param: SIM_KEYS["generate_grasps"], but `random` only for the random source, which
    alone reads it (so a setting of the random baseline does not rerun GM candidates)."""
    sim = sim_params(config, "generate_grasps")
    return sim if get(config, "sim.candidate_source") == "random" else {k: v for k, v in sim.items() if k != "random"}


def candidate_inputs(config: Mapping[str, Any], rules: Any) -> dict[str, str]:
    """generate_grasps' inputs: the shard's scenes and views, and for the `gm` source the learned models (their
    folder and summary table). Wildcards are filled by Snakemake (the patterns keep {split} and {shard})."""
    out = {"scenes": rules.sample_scenes.output.table, "views": rules.render_views.output.table}
    if get(config, "sim.candidate_source") == "gm":
        out["models"] = rules.learn_generative.output.models
        out["summary"] = rules.learn_generative.output.summary
    return out


def baseline_enabled(config: Mapping[str, Any]) -> bool:
    """The random baseline runs when asked for and the main source is not random already."""
    return bool(get(config, "grasping.baseline")) and get(config, "sim.candidate_source") != "random"


def evaluate_generative_inputs(config: Mapping[str, Any], rules: Any) -> dict[str, list[str]]:
    """Candidates and rollouts of every test shard: `<source>_candidates`, `<source>_rollouts` for the main source
    and, with the baseline, `random_candidates`, `random_rollouts`."""
    shards = [s for split, s in sim_shards(config) if split == "test"]
    pairs = [(get(config, "sim.candidate_source"), rules.generate_grasps, rules.rollout)]
    if baseline_enabled(config):
        pairs.append(("random", rules.generate_baseline, rules.rollout_baseline))
    out: dict[str, list[str]] = {}
    for name, gen, roll in pairs:
        out[f"{name}_candidates"] = [fmt(gen.output.table, split="test", shard=s) for s in shards]
        out[f"{name}_rollouts"] = [fmt(roll.output.table, split="test", shard=s) for s in shards]
    return out


def failure_inputs(config: Mapping[str, Any], rules: Any) -> dict[str, list[str]]:
    """The failure table's inputs: `evaluate_generative_inputs`' rollout tables (`<source>_rollouts`)."""
    return {k: v for k, v in evaluate_generative_inputs(config, rules).items() if k.endswith("_rollouts")}


def generative_targets(config: Mapping[str, Any], rules: Any) -> list[str]:
    """Demonstrations (tables, MCAP, Figure 5.3) and their re-execution under pose noise, the GM models and their
    summary, the baseline's rollouts, the Table 5.2 counterpart and its failure table (GM runs only)."""
    out = [*rules.demonstrate.output, *rules.learn_generative.output, *rules.demo_check.output]
    if get(config, "sim.candidate_source") == "gm":
        out += [*rules.evaluate_generative.output, *rules.failure_table.output]
        if baseline_enabled(config):
            out += [
                fmt(f, split="test", shard=s)
                for split, s in sim_shards(config)
                if split == "test"
                for f in (rules.rollout_baseline.output.table, rules.rollout_baseline.output.mcap)
            ]
    return out
