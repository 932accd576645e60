"""Job resources of every family (docs/scale.md, section 4): `mem_mb` from the benchmarked peak RSS, `runtime`
of the simulation-sized stages from the measured rates."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from pipeline.core.config import get

__all__ = ["SIM_CPU_S", "RUNTIME_MARGIN", "mem_mb", "sim_runtime"]


# CPU seconds per unit measured in the default run (benchmarks/results, loaded 2-core machine; docs/scale.md):
# the rates scripts/cost_thesis.py reports, used to size a job's `runtime` for the active profile.
SIM_CPU_S = {"sample_scenes": 1 / 26.7, "render_views": 1 / 29.7, "rollout": 1 / 11.8}
RUNTIME_MARGIN = 3  # a cluster's time limit: three times the projected CPU time, at least 5 min


def mem_mb(peak_mb: float, per_input_mb: float = 0.0) -> Callable[..., int]:
    """A rule's `mem_mb`: twice the peak RSS its benchmark measured in the default run (at least 1 GB) plus
    `per_input_mb` MB per MB of input (stages whose tables grow with the profile), rounded up to 500 MB, times the
    attempt, so a job retried by a cluster profile asks for more."""

    def mem(wildcards: Any, input: Any, attempt: int) -> int:
        need = 2 * peak_mb + per_input_mb * float(input.size_mb)
        return max(1000, int(-(-need // 500) * 500)) * attempt

    return mem


def sim_runtime(config: Mapping[str, Any], rule: str) -> int:
    """Minutes a shard of `rule` may run under `config`: its units (scenes, views, rollouts; GM generation by the
    cost model of pipeline.reporting.scale) at the measured rates, on the rule's threads, with RUNTIME_MARGIN."""
    from pipeline.reporting.scale import gm_cpu_s

    sim = get(config, "sim")
    scenes, threads = sim["scenes_per_shard"], 1
    if rule in ("generate_grasps", "paired_trial"):
        scenes = get(config, "trial.scenes_per_shard") if rule == "paired_trial" else scenes
        cpu = scenes * 2 * gm_cpu_s(config)  # x2: surface features and the load the rates were measured under
        threads = get(config, "trial.threads") if rule == "paired_trial" else 1
    elif rule == "render_views":
        cpu = scenes * sim["views_per_scene"] * SIM_CPU_S[rule]
    elif rule in ("rollout", "rollout_baseline"):
        per_scene = max(sim["candidates_per_scene"], sim["training_candidates_per_scene"])
        cpu, threads = scenes * per_scene * SIM_CPU_S["rollout"], sim["threads"]
    else:
        cpu = scenes * SIM_CPU_S[rule]
    return max(5, int(-(-RUNTIME_MARGIN * cpu / max(1, threads) // 60)))
