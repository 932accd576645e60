"""The cost of a profile, projected from a measured run (docs/scale.md).

A run writes one Snakemake benchmark TSV per job of its heavy rules (`benchmarks/results/<stage>/...tsv`: wall
seconds, peak RSS, CPU seconds) and one log per job. This module turns a measured run of one profile (the default)
into a throughput per stage (units of work per CPU second: rollouts, rendered views, scenes, images, objects, ...)
and projects another profile (the thesis's) stage by stage: jobs, units, CPU hours, minutes per job on the rule's
threads, peak memory, and storage (bytes per unit of the measured run's results).

Where a profile changes the cost of one unit (the generative model's settings, the networks' width and input
size, CoACD's), a cost model scales it (`gm_cpu_s`, `network_cost`, `COACD_FACTOR`); these are estimates, named as
such in the output. Rules without a benchmark file fall back on their log's first and last timestamps (wall seconds,
which equal CPU seconds for these one-thread jobs).
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

BENCH_COLUMNS = ["s", "h:m:s", "max_rss", "max_vms", "max_uss", "max_pss", "io_in", "io_out", "mean_load", "cpu_time"]
SPLITS = ("train", "test")

# GM generation, CPU seconds per reference cloud, split by phase as measured by benchmarks/bench_generative.py at the
# notes' settings (100,000 seeds, 5,000 query kernels, 10 + 60 annealing steps; README "Measured figures"): query
# densities scale with the query kernels, seed evaluation with the seeds, annealing with the survivors (seeds / 100
# after the two prunings) times the steps. At 10,000 seeds, 500 query kernels and 5 + 30 steps this gives 2.3 s, as
# measured there; at the default profile's 30,000 seeds and 10 + 90 steps 8.9 s (measured: 6.3 s at load about 3).
GM_PHASES = {"densities": 6.3, "seeds": 10.4, "annealing": 12.1}
GM_REFERENCE = {"query_kernels": 5000, "n_seeds": 100_000, "steps": 70}
# CoACD at its own defaults (the thesis profile's) against the default profile's coarser settings: docs/objects.md
# estimates an hour of CPU for 294 objects, about twice the default settings' measured 6.4 CPU s per object.
COACD_FACTOR = 2.0


def gm_cpu_s(config: Mapping[str, Any]) -> float:
    """Estimated CPU seconds of GM generation for one scene under `config`'s `grasping.gm` (model above)."""
    gm, ref = config["grasping"]["gm"], GM_REFERENCE
    steps = sum(gm["anneal_steps"])
    return (
        GM_PHASES["densities"] * gm["query_kernels"] / ref["query_kernels"]
        + GM_PHASES["seeds"] * gm["n_seeds"] / ref["n_seeds"]
        + GM_PHASES["annealing"] * gm["n_seeds"] / ref["n_seeds"] * steps / ref["steps"]
    )


def network_cost(config: Mapping[str, Any]) -> float:
    """Relative cost of one image through the evaluative networks: channels^2 x pixels (convolution FLOPs)."""
    ev = config["evaluative"]
    return ev["width"] ** 2 * ev["image_size"] ** 2


def coacd_cost(config: Mapping[str, Any]) -> float:
    return COACD_FACTOR if config["objects"]["coacd"]["threshold"] <= 0.05 else 1.0


def _shards(c: Mapping[str, Any]) -> list[str]:
    return [f"{s}_{i}" for s in SPLITS for i in range(int(c["sim"]["shards"][s]))]


def _per_scene(c: Mapping[str, Any], split: str) -> int:
    """Grasps executed per scene of `split` (training scenes: `sim.training_candidates_per_scene`)."""
    sim = c["sim"]
    return sim["training_candidates_per_scene"] if split == "train" else sim["candidates_per_scene"]


def _candidates(c: Mapping[str, Any], key: str) -> int:
    return c["sim"]["scenes_per_shard"] * _per_scene(c, "train" if key.startswith("train") else "test")


def _scenes(c: Mapping[str, Any], split: str) -> int:
    return int(c["sim"]["shards"][split]) * c["sim"]["scenes_per_shard"]


def _images(c: Mapping[str, Any], d: str, part: str = "both") -> int:
    size = c["shapes"]["sizes"].get(d, {"train": 0, "test": 0})
    return size["train"] + size["test"] if part == "both" else size[part]


def _test_shards(c: Mapping[str, Any]) -> list[str]:
    return [f"test_{i}" for i in range(int(c["sim"]["shards"]["test"]))] if c["grasping"]["baseline"] else []


def _grasps(c: Mapping[str, Any], split: str) -> int:
    return _scenes(c, split) * _per_scene(c, split)


@dataclass(frozen=True)
class StageCost:
    """How one rule's work grows with the profile: its jobs (keys as in its benchmark/log file names), the units
    of one job, the relative cost of one unit, its threads, and the results it writes (globs under results/)."""

    rule: str
    unit: str
    jobs: Callable[[Mapping[str, Any]], list[str]]
    units: Callable[[Mapping[str, Any], str], float]
    cost: Callable[[Mapping[str, Any]], float] = lambda c: 1.0
    threads: Callable[[Mapping[str, Any]], int] = lambda c: 1
    outputs: tuple[str, ...] = ()
    note: str = ""


def _datasets(key: str) -> Callable[[Mapping[str, Any]], list[str]]:
    return lambda c: list(c["chop_eval"][key])


# the evaluative networks' stages: one job per network, a unit costs `network_cost`, on the networks' threads
_NETWORK = {"cost": network_cost, "threads": lambda c: c["evaluative"]["threads"]}


STAGES: tuple[StageCost, ...] = (
    StageCost(
        "extract_features",
        "image",
        lambda c: list(c["shapes"]["datasets"][:5]),
        _images,
        outputs=("chop/*/layer1.parquet", "chop/*/layer1_images.parquet"),
    ),
    StageCost(
        "mine_layer",
        "training image",
        lambda c: list(c["shapes"]["datasets"][:5]),
        lambda c, d: _images(c, d, "train"),
        outputs=("chop/*/layers/*/*",),
        note="one job per (dataset, layer), layers summed; pairwise statistics grow faster than linearly",
    ),
    StageCost(
        "infer",
        "image",
        _datasets("infer_datasets"),
        _images,
        outputs=("chop/*/inference.parquet", "chop/*/inference_edges.parquet"),
    ),
    StageCost(
        "classify",
        "image x repeat",
        _datasets("classify_datasets"),
        lambda c, d: _images(c, d) * c["chop_eval"]["classify"]["repeats"],
        outputs=("chop/*/classification*",),
    ),
    StageCost(
        "growth",
        "unit count",
        lambda c: list(c["chop_eval"]["growth"]["experiments"]),
        lambda c, e: sum(c["chop_eval"]["growth"]["units"]),
        outputs=("chop/growth/*",),
    ),
    StageCost(
        "or_ablation",
        "image",
        lambda c: ["or_ablation"],
        lambda c, k: c["chop_eval"]["or_ablation"]["train_images"] + c["chop_eval"]["or_ablation"]["test_images"],
        outputs=("chop/or_ablation*",),
    ),
    StageCost(
        "make_objects",
        "object",
        lambda c: ["make_objects"],
        lambda c, k: sum(c["objects"]["counts"].values()),
        outputs=("objects/objects.parquet", "objects/meshes.parquet"),
    ),
    StageCost(
        "decompose_mesh",
        "object",
        lambda c: [f"object{i}" for i in range(sum(c["objects"]["counts"].values()))],
        lambda c, k: 1.0,
        cost=coacd_cost,
        outputs=("objects/*/mesh.obj", "objects/*/convex/*", "objects/*/model.xml", "objects/*/decomposition.json"),
        note="one job per object; CoACD settings: estimated factor",
    ),
    StageCost(
        "object_silhouettes",
        "silhouette",
        lambda c: ["objects"],
        lambda c, k: (
            sum(c["objects"]["counts"].values())
            * c["objects"]["silhouettes"]["n_azimuth"]
            * len(c["objects"]["silhouettes"]["elevations"])
        ),
        outputs=("shapes/objects/*",),
    ),
    StageCost(
        "demonstrate",
        "job",
        lambda c: ["demonstrate"],
        lambda c, k: 1.0,
        threads=lambda c: c["grasping"]["demonstrate"]["threads"],
        outputs=("grasping/demo*",),
    ),
    StageCost("learn_generative", "job", lambda c: ["learn_generative"], lambda c, k: 1.0, outputs=("grasping/gm/*",)),
    StageCost(
        "sample_scenes", "scene", _shards, lambda c, k: c["sim"]["scenes_per_shard"], outputs=("grasping/scenes/*/*",)
    ),
    StageCost(
        "render_views",
        "view",
        _shards,
        lambda c, k: c["sim"]["scenes_per_shard"] * c["sim"]["views_per_scene"],
        outputs=("grasping/views/*/*",),
    ),
    StageCost(
        "generate_grasps",
        "scene",
        _shards,
        lambda c, k: c["sim"]["scenes_per_shard"],
        cost=gm_cpu_s,
        outputs=("grasping/candidates/*/*",),
        note="GM settings: cost model gm_cpu_s",
    ),
    StageCost(
        "rollout",
        "rollout",
        _shards,
        _candidates,
        threads=lambda c: c["sim"]["threads"],
        outputs=("grasping/rollouts/*/*",),
    ),
    StageCost(
        "generate_baseline",
        "scene",
        _test_shards,
        lambda c, k: c["sim"]["scenes_per_shard"],
        outputs=("grasping/baseline/candidates/*/*",),
    ),
    StageCost(
        "rollout_baseline",
        "rollout",
        _test_shards,
        _candidates,
        threads=lambda c: c["sim"]["threads"],
        outputs=("grasping/baseline/rollouts/*/*",),
    ),
    StageCost("build_dataset", "rollout", lambda c: list(SPLITS), _grasps, outputs=("grasping/dataset/*",)),
    StageCost(
        "pretrain_backbone",
        "view-epoch x network cost",
        lambda c: list(c["evaluative"]["models"]),
        lambda c, m: (
            (c["evaluative"]["pretrain"]["max_views"] or _scenes(c, "train") * c["sim"]["views_per_scene"])
            * c["evaluative"]["pretrain"]["epochs"]
        ),
        **_NETWORK,
        outputs=("grasping/models/*_backbone*",),
        note="CPU figure; the thesis profile is meant for a GPU",
    ),
    StageCost(
        "train",
        "grasp-epoch x network cost",
        lambda c: list(c["evaluative"]["models"]),
        lambda c, m: _grasps(c, "train") * c["evaluative"]["epochs"],
        **_NETWORK,
        outputs=("grasping/models/*",),
        note="upper bound (early stopping, cached image pathway); CPU figure, meant for a GPU",
    ),
    StageCost(
        "predict",
        "grasp x network cost",
        lambda c: [f"{m}_test" for m in c["evaluative"]["models"]],
        lambda c, m: _grasps(c, "test"),
        **_NETWORK,
        outputs=("grasping/predictions/*/*",),
    ),
    StageCost(
        "paired_trial",
        "scene",
        lambda c: [str(i) for i in range(int(c["trial"]["shards"]))],
        lambda c, k: c["trial"]["scenes_per_shard"],
        cost=gm_cpu_s,
        threads=lambda c: c["trial"]["threads"],
        outputs=("grasping/paired/*",),
        note="dominated by GM generation: cost model gm_cpu_s",
    ),
)
# the benchmark file of each rule, when it is not benchmarks/results/<rule>/<key>.tsv
BENCH_FILES = {
    "mine_layer": "mine_layer/{key}_layer*.tsv",
    "demonstrate": "demonstrate.tsv",
    "learn_generative": "learn_generative.tsv",
    "or_ablation": "or_ablation.tsv",
    "make_objects": "objects/make_objects.tsv",
    "decompose_mesh": "objects/decompose/*.tsv",  # one file per object id
    "object_silhouettes": "shapes/objects.tsv",
}
# rules measured from their logs in runs older than their benchmark directive (a benchmark file wins)
LOG_FILES = {"sample_scenes", "generate_grasps", "generate_baseline", "predict"}
_CLOCK = re.compile(r"^(\d\d):(\d\d):(\d\d) ")


def read_benchmark(path: Path) -> dict[str, float]:
    """One Snakemake benchmark TSV (last row: the final attempt) as {wall_s, cpu_s, max_rss_mb}."""
    row = pd.read_csv(path, sep="\t").iloc[-1]
    return {"wall_s": float(row["s"]), "cpu_s": float(row["cpu_time"]), "max_rss_mb": float(row["max_rss"])}


def log_seconds(path: Path) -> float:
    """Seconds between a job log's first and last timestamped lines (HH:MM:SS, across midnight)."""
    stamps = [m.groups() for m in map(_CLOCK.match, path.read_text().splitlines()) if m]
    if len(stamps) < 2:
        return float("nan")
    first, last = (int(h) * 3600 + int(m) * 60 + int(s) for h, m, s in (stamps[0], stamps[-1]))
    return float((last - first) % 86400)


def measure(stage: StageCost, bench: Path, logs: Path, keys: list[str]) -> dict[str, float] | None:
    """CPU and wall seconds summed over the measured run's jobs of `stage`, the largest peak RSS; None if unmeasured."""
    files: set[Path] = set()  # a pattern may match every job's file (one per object id)
    for key in keys:
        files |= set(bench.glob(BENCH_FILES.get(stage.rule, f"{stage.rule}/{key}.tsv").format(key=key)))
    rows = [read_benchmark(p) for p in sorted(files)]
    for key in keys:  # a job measured by its benchmark file is not counted again from its log
        if (bench / BENCH_FILES.get(stage.rule, f"{stage.rule}/{key}.tsv").format(key=key)).exists():
            continue
        if stage.rule in LOG_FILES and (logs / stage.rule / f"{key}.log").exists():
            s = log_seconds(logs / stage.rule / f"{key}.log")
            rows.append({"wall_s": s, "cpu_s": s, "max_rss_mb": float("nan")})
    if not rows:
        return None
    df = pd.DataFrame(rows)
    return {"cpu_s": df.cpu_s.sum(), "wall_s": df.wall_s.sum(), "max_rss_mb": df.max_rss_mb.max(), "files": len(df)}


def storage_bytes(results: Path, stage: StageCost) -> int:
    return sum(p.stat().st_size for g in stage.outputs for p in results.glob(g) if p.is_file())


def project(measured: Mapping[str, Any], target: Mapping[str, Any], run: Path) -> pd.DataFrame:
    """Per stage: the measured run's throughput under config `measured` (its folder `run` holds
    benchmarks/results, logs, results) and the projection for config `target`."""
    bench, logs, results = run / "benchmarks" / "results", run / "logs", run / "results"
    rows = []
    for st in STAGES:
        keys = st.jobs(measured)
        m = measure(st, bench, logs, keys)
        units = sum(st.units(measured, k) for k in keys)
        t_keys = st.jobs(target)
        t_units = [st.units(target, k) for k in t_keys]
        factor = st.cost(target) / st.cost(measured)
        row = {"stage": st.rule, "unit": st.unit, "measured_jobs": len(keys), "measured_units": units}
        if m is None or not units or not m["cpu_s"] > 0:
            rows.append({**row, "note": "not measured"})
            continue
        per_unit = m["cpu_s"] / units * factor  # target CPU seconds per unit
        cpu = [u * per_unit for u in t_units]
        size = storage_bytes(results, st)
        rows.append({
            **row,
            "measured_cpu_s": m["cpu_s"],
            "units_per_cpu_s": units / m["cpu_s"],
            "max_rss_mb": m["max_rss_mb"],
            "cost_factor": factor,
            "target_jobs": len(t_keys),
            "target_units": sum(t_units),
            "target_core_h": sum(cpu) / 3600,
            "target_job_min": max(cpu, default=0.0) / 60 / max(1, st.threads(target)),
            "target_storage_gb": size / units * sum(t_units) / 1e9,
            "note": st.note,
        })  # fmt: skip
    return pd.DataFrame(rows)


def markdown(df: pd.DataFrame) -> str:
    """The projection as a Markdown table (the README's "Running at scale" and docs/scale.md)."""
    head = ("| stage | unit | measured: units / CPU s | peak RSS MB | cost factor | target jobs | target units "
            "| core-hours | minutes per job | storage GB | note |")  # fmt: skip
    lines = [head, "|" + " --- |" * 11]
    for r in df.to_dict("records"):
        if "target_core_h" not in r or pd.isna(r.get("target_core_h")):
            lines.append(f"| {r['stage']} | {r['unit']} | - | - | - | - | - | - | - | - | {r.get('note', '')} |")
            continue
        lines.append(
            f"| {r['stage']} | {r['unit']} | {r['units_per_cpu_s']:.3g} | {r['max_rss_mb']:.0f} | {r['cost_factor']:.3g} "
            f"| {r['target_jobs']} | {r['target_units']:,.0f} | {r['target_core_h']:,.1f} | {r['target_job_min']:,.1f} "
            f"| {r['target_storage_gb']:.2f} | {r['note']} |"
        )
    total = df.get("target_core_h", pd.Series(dtype=float)).sum()
    gb = df.get("target_storage_gb", pd.Series(dtype=float)).sum()
    lines.append(f"| **total** | | | | | {int(df.get('target_jobs', pd.Series([0])).sum())} | | **{total:,.0f}** | "
                 f"| **{gb:,.1f}** | |")  # fmt: skip
    return "\n".join(lines)
