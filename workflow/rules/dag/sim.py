"""sim.smk, the simulation (Sections 5.3, 5.4): the `sim` keys each stage reads, the object files a scene
needs, the (split, shard) pairs of the profile."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from pipeline.core.config import get

from .common import fmt, pick
from .objects import per_object, per_split_object, split_digest

__all__ = [
    "SIM_SPLITS",
    "SIM_KEYS",
    "sim_params",
    "sim_object_inputs",
    "object_model_inputs",
    "split_object_inputs",
    "split_objects_param",
    "sim_shards",
    "sim_targets",
]


SIM_SPLITS = ("train", "test")

# The `sim` keys each script reads, through the pipeline.sim.stages function it calls.
SIM_KEYS = {
    # stages.sample_scenes: SceneRanges.from_config(scenes + views), the number of scenes; stages.settle_scenes:
    # Settle.from_config(settle) and physics_kwargs (the four solver keys: the rollouts' physics)
    "sample_scenes": (
        "scenes",
        "scenes_per_shard",
        "views_per_scene",
        "settle",
        "physics.timestep",
        "physics.impratio",
        "physics.noslip_iterations",
        "physics.iterations",
    ),
    # the script (camera.gl/backend, robot_view, figures, robot_camera) and stages.render_scene_views (camera,
    # NoiseModel.from_config(noise), physics_kwargs: the four solver keys; no hand is built)
    "render_views": (
        "camera",
        "noise",
        "physics.timestep",
        "physics.impratio",
        "physics.noslip_iterations",
        "physics.iterations",
        "robot_view",
        "robot_camera",
        "figures",
    ),
    # generate_grasps (generative.smk), pipeline.grasping.generative.sources.generate_candidates: the counts (the
    # training split's through candidate_settings) and, for the random source (generate_random), `random`; the gm
    # source's rule leaves `random` out (dag.candidate_sim_params)
    "generate_grasps": ("random", "candidates_per_scene", "training_candidates_per_scene", "views_per_scene"),
    # stages.run_rollouts: Timing.from_config(executor) + executor.chunk, mcap, the executor's threads,
    # physics_kwargs and hand_settings (every physics key)
    "rollout": ("executor", "mcap", "threads", "physics"),
}


def sim_params(config: Mapping[str, Any], rule: str) -> dict[str, Any]:
    """The `sim` keys of SIM_KEYS[rule], passed as the rule's `sim` param."""
    return pick(config, "sim", SIM_KEYS[rule])


def sim_object_inputs(rules: Any) -> dict[str, str]:
    """The object set's files a scene needs: the catalogue and, as an 'every model.xml exists' token, the
    objects stage's aggregate decomposition table (docs/objects.md). Empty when the objects rules are absent."""
    if not (rules.has("make_objects") and rules.has("collect_decompositions")):
        return {}
    return {"catalog": rules.make_objects.output.table, "models": rules.collect_decompositions.output.table}


def object_model_inputs(rules: Any, checkpoints: Any) -> dict[str, Callable[[Any], list[str]]]:
    """Every object's MuJoCo model and convex parts, which the simulation stages read through the catalogue's
    paths: declared, so a job run away from a shared filesystem gets them (docs/scale.md). Empty without the
    objects rules."""
    if not sim_object_inputs(rules):
        return {}
    return {
        "model_files": per_object(checkpoints, rules.decompose_mesh.output.model),
        "convex_parts": per_object(checkpoints, rules.decompose_mesh.output.convex),
    }


def split_object_inputs(rules: Any, checkpoints: Any, split: str | None = None) -> dict[str, Any]:
    """A scene stage's object inputs scoped to one split (`split`, else the job's {split} wildcard): the catalogue
    and the decomposition table ancient (rewritten whenever any object changes), the split's own models and convex
    parts declared; `split_objects_param` reruns the stage when its split's catalogue rows change. Adding a test
    object thus reruns no training-side stage. Empty without the objects rules."""
    base = sim_object_inputs(rules)
    if not base:
        return {}
    from snakemake.io import ancient

    return {
        "catalog": ancient(base["catalog"]),
        "models": ancient(base["models"]),
        "model_files": per_split_object(checkpoints, rules.decompose_mesh.output.model, split),
        "convex_parts": per_split_object(checkpoints, rules.decompose_mesh.output.convex, split),
    }


def split_objects_param(rules: Any, checkpoints: Any, split: str | None = None) -> Callable[[Any], str] | str:
    """The digest of the split's catalogue rows (`split_digest`), or "" without the objects rules."""
    return split_digest(checkpoints, split) if sim_object_inputs(rules) else ""


def sim_shards(config: Mapping[str, Any]) -> list[tuple[str, int]]:
    """(split, shard) pairs of the active profile."""
    counts = get(config, "sim.shards")
    return [(split, i) for split in SIM_SPLITS for i in range(int(counts[split]))]


def sim_targets(config: Mapping[str, Any], rules: Any) -> list[str]:
    """Rollouts (+ MCAP) of every shard and the view pictures of shard 0 of each split."""
    out: list[str] = []
    for split, shard in sim_shards(config):
        wc = {"split": split, "shard": shard}
        out += [fmt(rules.rollout.output.table, **wc), fmt(rules.rollout.output.mcap, **wc)]
        if shard == 0:
            out += [fmt(rules.render_views.output.colourised, **wc), fmt(rules.render_views.output.cameras, **wc)]
    return out
