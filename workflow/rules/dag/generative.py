"""generative.smk, the generative model GM (Sections 5.2, 5.5): the `grasping` and `sim` keys of the
demonstrator and GM's stages, generate_grasps' inputs per candidate source, the random baseline and the Table 5.2
counterpart."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from pipeline.core.config import get

from .common import fmt, pick
from .sim import sim_shards

__all__ = [
    "GRASPING_KEYS",
    "GRASPING_SIM_KEYS",
    "grasping_params",
    "grasping_sim_params",
    "candidate_params",
    "candidate_inputs",
    "baseline_enabled",
    "evaluate_generative_inputs",
    "generative_targets",
]


# The `grasping` keys each script reads; the `sim` keys the demonstrator shares with the rollouts and views.
GRASPING_KEYS = {
    # the script: DemoConfig.from_config(demonstrate), the demo views' depth backend
    "demonstrate": ("demonstrate", "demo_backend"),
    # GMParams.from_config(gm)
    "learn_generative": ("gm",),
}
GRASPING_SIM_KEYS = {
    # demonstration.demonstrate: physics_kwargs + HandSettings (physics), Timing (executor); demo_views.render_views:
    # Intrinsics (camera), NoiseModel (noise), the normal neighbours (camera)
    "demonstrate": ("physics", "executor", "camera", "noise"),
}


def grasping_params(config: Mapping[str, Any], rule: str) -> dict[str, Any]:
    """The `grasping` keys of GRASPING_KEYS[rule] (learn_generative: the `gm` mapping itself)."""
    if rule in ("learn_generative", "generate_grasps"):
        return dict(get(config, "grasping.gm"))
    return pick(config, "grasping", GRASPING_KEYS[rule])


def grasping_sim_params(config: Mapping[str, Any], rule: str) -> dict[str, Any]:
    """The `sim` keys of GRASPING_SIM_KEYS[rule]."""
    return pick(config, "sim", GRASPING_SIM_KEYS[rule])


def candidate_params(config: Mapping[str, Any]) -> dict[str, Any]:
    """generate_grasps' `gm` param: the GM parameters for the `gm` source, nothing for `random` (so a GM setting
    does not rerun random candidates)."""
    return grasping_params(config, "generate_grasps") if get(config, "sim.candidate_source") == "gm" else {}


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


def generative_targets(config: Mapping[str, Any], rules: Any) -> list[str]:
    """Demonstrations (tables, MCAP, Figure 5.3), the GM models and their summary, the baseline's rollouts and the
    Table 5.2 counterpart (GM runs only)."""
    out = [*rules.demonstrate.output, *rules.learn_generative.output]
    if get(config, "sim.candidate_source") == "gm":
        out += list(rules.evaluate_generative.output)
        if baseline_enabled(config):
            out += [
                fmt(f, split="test", shard=s)
                for split, s in sim_shards(config)
                if split == "test"
                for f in (rules.rollout_baseline.output.table, rules.rollout_baseline.output.mcap)
            ]
    return out
