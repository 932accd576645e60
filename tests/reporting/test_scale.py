"""The thesis-scale DAG: its dry run is quick, its shards make jobs of minutes, and the cost
projection (pipeline.reporting.scale, scripts/cost_thesis.py) computes what it says from benchmark files."""

from __future__ import annotations

import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
import yaml
from snakemake.utils import update_config

from pipeline.config import validate_config
from pipeline.reporting import scale
from tests.conftest import ROOT, run_snakemake

THESIS = ROOT / "profiles" / "thesis.yaml"


def profile(*overlays: dict) -> dict:
    config = yaml.safe_load((ROOT / "config.yaml").read_text())
    for o in overlays:
        update_config(config, o)
    return validate_config(config)


@pytest.mark.dag
def test_thesis_dag_dry_run_takes_at_most_30_seconds(tmp_path):
    """`snakemake -n --configfile profiles/thesis.yaml all`: the whole DAG up to the checkpoints (about 4,200 jobs).
    The limit holds on the CPU time of the Snakemake process; wall time is checked against it scaled by the load of
    this shared machine (other jobs running beside the suite)."""
    before, start = resource.getrusage(resource.RUSAGE_CHILDREN), time.perf_counter()
    proc = run_snakemake("-n", "all", "--configfile", str(THESIS), cwd=tmp_path)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    out = proc.stdout + proc.stderr
    assert "rollout" in out and "generate_grasps" in out
    load = max(1.0, os.getloadavg()[0] / (os.cpu_count() or 1))
    # CPU time grows too when other jobs share the cores (caches, hyperthreads): 17-18 CPU s alone, 26.3 CPU s
    # (153 s wall) at load 5.8 per core, within 15 % of a fixed 30 s; at most twice the CPU time when shared.
    assert cpu <= 30 * min(2.0, load), f"dry run: {cpu:.1f} CPU s at load {load:.1f} per core"
    assert wall <= 30 * load, f"dry run: {wall:.1f} s wall at load {load:.1f} per core"


def test_thesis_shards_make_jobs_of_minutes():
    """The per-shard work of the thesis profile, at the throughput the cost model assumes, is minutes per job."""
    t = profile(yaml.safe_load(THESIS.read_text()))
    sim = t["sim"]
    assert sim["shards"]["train"] * sim["scenes_per_shard"] >= 20_000  # 5.3.3: 20,025 training scenes
    gm_minutes = sim["scenes_per_shard"] * scale.gm_cpu_s(t) / 60
    assert 10 <= gm_minutes <= 120, gm_minutes  # one core, unloaded: the cost model's estimate
    rollouts = sim["scenes_per_shard"] * sim["training_candidates_per_scene"]
    assert 1_000 <= rollouts <= 10_000


def test_gm_cost_model_matches_the_measured_phases():
    """At the benchmark's settings the model returns the benchmark's phases; at 10,000 seeds, 500 query kernels and
    5 + 30 steps (the run whose logs measured 2.3-2.5 s per scene), 2.3 s; the thesis's settings cost ten times the
    default profile's and more."""
    ref = scale.GM_REFERENCE
    cfg = {
        "grasping": {"gm": {"query_kernels": ref["query_kernels"], "n_seeds": ref["n_seeds"], "anneal_steps": [10, 60]}}
    }
    assert scale.gm_cpu_s(cfg) == pytest.approx(sum(scale.GM_PHASES.values()))
    small = {"grasping": {"gm": {"n_seeds": 10_000, "query_kernels": 500, "anneal_steps": [5, 30]}}}
    assert scale.gm_cpu_s(profile(small)) == pytest.approx(2.3, abs=0.1)
    thesis = scale.gm_cpu_s(profile(yaml.safe_load(THESIS.read_text())))
    assert thesis > 40 * scale.gm_cpu_s(profile(small)) and thesis > 10 * scale.gm_cpu_s(profile())


def test_log_seconds_reads_first_and_last_stamp(tmp_path):
    log = tmp_path / "x.log"
    log.write_text("23:59:50 INFO start\nno stamp here\n00:00:20 INFO done\n")
    assert scale.log_seconds(log) == 30


def _bench(path: Path, cpu: float, wall: float, rss: float) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    cols = scale.BENCH_COLUMNS
    row = [wall, "0:00:00", rss, 0, 0, 0, 0, 0, 50, cpu]
    path.write_text("\t".join(cols) + "\n" + "\t".join(map(str, row)) + "\n")


def test_projection_scales_measured_rollouts_to_the_target(tmp_path):
    """Two measured rollout shards of 40 scenes x the default's training / test candidates at 100 CPU s each -> the
    target's rollouts at the same rate; storage per rollout carried over."""
    d = profile()
    _bench(tmp_path / "benchmarks/results/rollout/train_0.tsv", 100.0, 60.0, 400.0)
    _bench(tmp_path / "benchmarks/results/rollout/test_0.tsv", 100.0, 60.0, 500.0)
    (tmp_path / "results/grasping/rollouts/train").mkdir(parents=True)
    (tmp_path / "results/grasping/rollouts/train/0.parquet").write_bytes(b"x" * 2000)
    measured = profile({"sim": {"shards": {"train": 1, "test": 1}}})
    target = profile({"sim": {"shards": {"train": 10, "test": 1}}})
    df = scale.project(measured, target, tmp_path).set_index("stage")
    r = df.loc["rollout"]
    per_train, per_test = d["sim"]["training_candidates_per_scene"], d["sim"]["candidates_per_scene"]
    units = 40 * per_train + 40 * per_test
    assert r.measured_units == units
    assert r.units_per_cpu_s == pytest.approx(units / 200)
    t_units = 10 * 40 * per_train + 40 * per_test
    assert r.target_units == t_units and r.target_jobs == 11
    assert r.target_core_h == pytest.approx(t_units * 200 / units / 3600)
    assert r.target_job_min == pytest.approx(40 * per_train * 200 / units / 60 / d["sim"]["threads"])
    assert r.target_storage_gb == pytest.approx(2000 / units * t_units / 1e9)
    assert r.max_rss_mb == 500
    assert df.loc["render_views"].note == "not measured"
    assert "| rollout | rollout |" in scale.markdown(df.reset_index())


def test_a_job_with_a_benchmark_file_is_not_counted_again_from_its_log(tmp_path):
    """generate_grasps had no benchmark directive in older runs (its logs measured it); now both exist: once."""
    st = next(s for s in scale.STAGES if s.rule == "generate_grasps")
    bench, logs = tmp_path / "benchmarks/results", tmp_path / "logs"
    _bench(bench / "generate_grasps/train_0.tsv", 100.0, 120.0, 400.0)
    (logs / "generate_grasps").mkdir(parents=True)
    for key in ("train_0", "train_1"):  # train_1: an older run's job, its log only
        (logs / "generate_grasps" / f"{key}.log").write_text("10:00:00 start\n10:00:50 done\n")
    m = scale.measure(st, bench, logs, ["train_0", "train_1"])
    assert (m["files"], m["cpu_s"], m["wall_s"]) == (2, 150.0, 170.0)


def test_cost_script_runs_on_a_measured_folder(tmp_path):
    _bench(tmp_path / "benchmarks/results/render_views/train_0.tsv", 30.0, 30.0, 700.0)
    out = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "cost_thesis.py"), "--run", str(tmp_path), "--csv", str(tmp_path / "c.csv")],
        capture_output=True, text=True, check=True, timeout=120,
    ).stdout  # fmt: skip
    assert "| render_views | view |" in out and "**total**" in out
    table = pd.read_csv(tmp_path / "c.csv").set_index("stage")
    assert table.loc["render_views", "target_jobs"] == sum(yaml.safe_load(THESIS.read_text())["sim"]["shards"].values())


def test_rule_memory_is_twice_the_measured_peak_plus_input_and_grows_per_attempt():
    from types import SimpleNamespace

    from tests.conftest import workflow_dag

    dag = workflow_dag()
    mem = dag.mem_mb(737)
    assert mem(None, SimpleNamespace(size_mb=0), 1) == 1500
    assert mem(None, SimpleNamespace(size_mb=0), 2) == 3000
    assert dag.mem_mb(100)(None, SimpleNamespace(size_mb=0), 1) == 1000  # at least 1 GB
    assert dag.mem_mb(1277, 3)(None, SimpleNamespace(size_mb=1000), 1) == 6000  # 2554 + 3000, up in 500 MB steps


def test_sim_runtime_follows_the_profile():
    from tests.conftest import workflow_dag

    dag = workflow_dag()
    d, t = profile(), profile(yaml.safe_load(THESIS.read_text()))
    assert dag.sim_runtime(d, "render_views") == 5  # the floor
    # GM at the thesis's settings: 25 scenes x 2 x gm_cpu_s, three times over
    assert dag.sim_runtime(t, "generate_grasps") == pytest.approx(3 * 25 * 2 * scale.gm_cpu_s(t) / 60, abs=1)
    rollouts = 25 * 100 * dag.SIM_CPU_S["rollout"] / t["sim"]["threads"]
    assert dag.sim_runtime(t, "rollout") == max(5, -(-3 * rollouts // 60))
