"""The simulation stages in the DAG (smoke profile): a rollout job killed midway leaves no partial table, and the
rerun redoes only the missing shard."""

import os
import re
import signal
import subprocess
import sys
import time

import pytest
from conftest import ROOT, run_snakemake

from pipeline.core.formats import read_metadata, read_parquet
from pipeline.core.mcap import mcap_summary

SMOKE = ["--configfile", str(ROOT / "profiles" / "smoke.yaml")]
TRAIN = "results/grasping/rollouts/train/0.parquet"
TEST = "results/grasping/rollouts/test/0.parquet"


def planned(cwd, *targets):
    out = run_snakemake("-n", "--cores", "2", *targets, *SMOKE, cwd=cwd).stdout
    stats = out.split("Job stats:")[1] if "Job stats:" in out else ""
    return {m.group(1): int(m.group(2)) for m in re.finditer(r"^(\w+)\s+(\d+)$", stats, re.M)}, out


@pytest.mark.slow
def test_killed_rollout_leaves_no_table_and_rerun_redoes_only_it(tmp_path):
    from pipeline.core.atomic import partial_files

    run_snakemake("--cores", "2", TRAIN, *SMOKE, cwd=tmp_path)
    table = read_parquet(tmp_path / TRAIN)
    # the smoke profile's training scenes execute sim.training_candidates_per_scene (8) grasps each
    assert len(table) == 8 and set(table.outcome) <= {"success", "failure", "dropped", "unstable", "invalid"}
    assert read_metadata(tmp_path / TRAIN)["summary"]  # the success statistics over counted grasps
    assert read_metadata(tmp_path / TRAIN)["seed"]
    assert sum(mcap_summary(tmp_path / TRAIN.replace(".parquet", ".mcap")).values()) > 0

    # Start the test shard and kill it while its rollout runs.
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    cmd = [
        sys.executable,
        "-m",
        "snakemake",
        "-s",
        str(ROOT / "Snakefile"),
        "-d",
        str(tmp_path),
        "--cores",
        "2",
        TEST,
        *SMOKE,
    ]
    proc = subprocess.Popen(
        cmd, cwd=tmp_path, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
    )
    # Kill it (SIGKILL: no Python cleanup runs) once the rollout's MCAP temp file exists, i.e. mid-write.
    folder = tmp_path / TEST.rsplit("/", 1)[0]
    final = {"0.parquet", "0.mcap"}
    deadline = time.time() + 300
    while time.time() < deadline and proc.poll() is None and not partial_files(folder / "0.mcap"):
        time.sleep(0.02)
    assert partial_files(folder / "0.mcap"), "the test shard's rollout never started writing (or ended first)"
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    left = {p.name for p in folder.iterdir()}
    assert not left & final, f"a killed job leaves no final name: {left}"
    assert left and all(".partial-" in name for name in left), left

    jobs, out = planned(tmp_path, "--rerun-incomplete", TRAIN, TEST)
    assert jobs.get("rollout") == 1, out
    assert "rollouts/train/0" not in out.split("Job stats:")[1], out
    run_snakemake("--unlock", *SMOKE, cwd=tmp_path)  # the killed run's lock, as after any crash
    run_snakemake("--cores", "2", "--rerun-incomplete", TRAIN, TEST, *SMOKE, cwd=tmp_path)
    assert len(read_parquet(tmp_path / TEST)) == 4
    assert {p.name for p in folder.iterdir()} == final, "the rerun removed the killed job's temp files"
    assert not [p for p in (tmp_path / "results").rglob("*") if ".partial-" in p.name]
    jobs, _ = planned(tmp_path, TRAIN, TEST)
    assert not jobs.get("rollout")
