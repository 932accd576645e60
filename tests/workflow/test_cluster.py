"""Cluster execution: the smoke DAG's Part I and Part II chains through
snakemake-executor-plugin-cluster-generic with scripts/local_cluster.py, which runs every job as its own process in
a fresh copy of the workflow code plus the job's declared inputs and copies back only its declared outputs; a job
that reads an undeclared input or writes an undeclared output fails. And the SLURM and Kubernetes profiles dry-run.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import ROOT, run_snakemake
from tests.helpers.tables import assert_same_table

pytestmark = pytest.mark.dag
SMOKE = str(ROOT / "profiles" / "smoke.yaml")
SCRIPT = f"{sys.executable} {ROOT / 'scripts' / 'local_cluster.py'}"
LOCAL = ["--profile", str(ROOT / "profiles" / "cluster-generic-local"), "--cluster-generic-submit-cmd",
         f"{SCRIPT} submit", "--cluster-generic-status-cmd", f"{SCRIPT} status"]  # fmt: skip
# Crosses shapes -> chop (checkpoints per layer) and objects (checkpoint) -> decompositions -> scenes -> views ->
# candidates -> rollouts; the random candidate source and two CHOP layers keep it within a few minutes.
TARGETS = [
    "results/chop/animals/vocabulary/parts.parquet",
    "results/grasping/rollouts/test/0.parquet",
    "results/objects/gallery.png",
]  # reads every mesh through the declared bundle
OVERLAY = "chop: {max_layers: 2}\nsim: {candidate_source: random}\n"


@pytest.fixture(scope="module")
def cluster_run(tmp_path_factory):
    work = tmp_path_factory.mktemp("cluster")
    (work / "overlay.yaml").write_text(OVERLAY)
    configs = ["--configfile", SMOKE, str(work / "overlay.yaml")]
    proc = run_snakemake(*TARGETS, *LOCAL, "-j", "3", *configs, cwd=work, timeout=900)
    again = run_snakemake(*TARGETS, "-n", "--cores", "1", *configs, cwd=work)
    local = tmp_path_factory.mktemp("local")
    run_snakemake(*TARGETS, "--cores", "2", *configs, cwd=local)
    return work, proc, again, local


def test_every_job_ran_in_its_own_copy_and_declared_all_it_wrote(cluster_run):
    work, proc, _, _ = cluster_run
    out = proc.stdout + proc.stderr
    submitted = re.findall(r"Submitted job \d+ with external jobid '([^']+)'", out)
    jobs = sorted(Path(j) for j in submitted)
    rules = {j.name.rsplit("-", 2)[0] for j in jobs}
    assert {"prepare_shapes", "mine_layer", "vocabulary", "make_objects", "decompose_mesh", "sample_scenes"} <= rules
    assert {"render_views", "generate_grasps", "rollout", "gallery_objects"} <= rules
    for job in jobs:
        assert (job / "status").read_text().strip() == "success", job.name
        assert json.loads((job / "undeclared.json").read_text()) == [], job.name
        assert not (job / "work").exists(), f"{job.name}: its copy is removed after success"
        script = (job / "jobscript.run.sh").read_text()
        assert f"cd {job / 'work'}" in script and str(ROOT / "Snakefile") not in script, job.name
    for target in TARGETS:
        assert (work / target).stat().st_size > 0, target


def test_the_outputs_brought_back_are_complete_for_a_local_scheduler(cluster_run):
    _, _, again, _ = cluster_run
    assert "Nothing to be done" in again.stdout + again.stderr


def test_tables_equal_a_local_run(cluster_run):
    """The same targets with the local executor: every Parquet table equal (timing columns excepted)."""
    work, _, _, local = cluster_run
    tables = {str(p.relative_to(work)) for p in (work / "results").rglob("*.parquet")}
    assert tables == {str(p.relative_to(local)) for p in (local / "results").rglob("*.parquet")}
    assert len(tables) >= 15
    for name in sorted(tables):
        assert_same_table(work / name, local / name, metadata=False)


MINI = """rule all:
    input: "b.txt", "c.txt"

rule a:
    output: "a.txt"
    shell: "echo a > {output}"

rule b:  # reads side.txt, which it does not declare
    input: "a.txt"
    output: "b.txt"
    shell: "cat {input} side.txt > {output}"

rule c:  # writes extra.txt, which it does not declare
    input: "a.txt"
    output: "c.txt"
    shell: "cat {input} > {output}; echo extra > extra.txt"
"""


def test_an_undeclared_input_or_output_fails_the_job(tmp_path):
    (tmp_path / "Snakefile").write_text(MINI)
    (tmp_path / "side.txt").write_text("in the working directory, declared by no rule\n")
    cmd = ["--executor", "cluster-generic", "--cluster-generic-submit-cmd", f"{SCRIPT} submit",
           "--cluster-generic-status-cmd", f"{SCRIPT} status", "-j", "2", "-k", "--latency-wait", "1"]  # fmt: skip
    proc = subprocess.run(
        [sys.executable, "-m", "snakemake", "-s", str(tmp_path / "Snakefile"), "-d", str(tmp_path), *cmd],
        cwd=tmp_path, capture_output=True, text=True, timeout=300, env={**os.environ, "PYTHONPATH": str(ROOT)},
    )  # fmt: skip
    assert proc.returncode != 0

    def undeclared(rule: str) -> list[list[str]]:
        return [json.loads(p.read_text()) for p in tmp_path.glob(f".snakemake/local-cluster/{rule}-*/undeclared.json")]

    assert (tmp_path / "a.txt").exists() and undeclared("a") == [[]], "a is self-contained"
    assert not (tmp_path / "b.txt").exists(), "b's copy had no side.txt"
    assert not (tmp_path / "c.txt").exists() and not (tmp_path / "extra.txt").exists()
    assert undeclared("c") == [["extra.txt"]], "undeclared files stay in the job's copy and fail the job"


# The evaluative networks (5.3) run on GPUs at scale; the other seeds' copies (`use rule`) are named too.
GPU_RULES = {"pretrain_backbone", "train", "predict", "train_seed", "predict_seed"}
GPU_KEYS = {
    "slurm": {"gres": "gpu:1", "slurm_partition": "gpu"},
    "kubernetes": {"gpu": "1", "gpu_manufacturer": "nvidia"},
}
# The rules carry `message:`, so a dry run prints one line per job and no resources; this runs the same CLI with
# Snakemake's own job block (rule name, ..., `resources:`) printed for every job instead.
JOB_BLOCKS = (
    "import snakemake.logging as L; "
    "L.DefaultFormatter.format_job_info = lambda self, msg: chr(10).join(self._format_job_info(msg)); "
    "from snakemake.cli import main; main()"
)


def dry_run_jobs(*args: str, cwd: Path) -> str:
    """The dry run's output with every job's block."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    cmd = [sys.executable, "-c", JOB_BLOCKS, "-s", str(ROOT / "Snakefile"), "-d", str(cwd), "-n", *args]
    proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=1800)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out[-6000:]
    return out


def job_resources(out: str) -> list[tuple[str, dict[str, str]]]:
    """(rule, resources) of every job block in a dry run's output: what the executor would receive."""
    jobs = []
    for block in re.split(r"^(?=(?:local)?(?:rule|checkpoint) \w+:$)", out, flags=re.M)[1:]:
        rule = re.match(r"(?:local)?(?:rule|checkpoint) (\w+):", block).group(1)
        res = re.search(r"^    resources: (.*)$", block, re.M)
        items = res.group(1).split(", ") if res else []
        jobs.append((rule, dict(kv.split("=", 1) for kv in items)))
    return jobs


def assert_gpu_reaches_the_networks_only(jobs: list[tuple[str, dict[str, str]]], gpu: dict[str, str]) -> None:
    for rule, res in jobs:
        if rule in GPU_RULES:
            assert gpu.items() <= res.items(), (rule, res)
        else:
            assert not any(res.get(k) == v for k, v in gpu.items()), (rule, res)


def test_every_profiles_set_resources_name_real_rules(tmp_path):
    """A misspelt rule in a profile's set-resources would silently give no job its resources."""
    import yaml

    rules = set(run_snakemake("--list-rules", cwd=tmp_path).stdout.split())
    assert GPU_RULES | {"rollout", "generate_grasps"} <= rules
    profiles = sorted((ROOT / "profiles").glob("*/config.yaml"))
    assert {p.parent.name for p in profiles} >= {"slurm", "kubernetes", "cluster-generic-local", "laptop"}
    for path in profiles:
        named = set(yaml.safe_load(path.read_text()).get("set-resources", {}))
        assert named <= rules, (path.parent.name, named - rules)


# The thesis's DAG (900 rollout shards) through one profile; the default DAG through the other, which proves the same
# mapping of resources to jobs at a third of the dry run's cost (the thesis DAG's dry run alone: tests/reporting).
@pytest.mark.parametrize(
    "profile,plugin,config,min_shards", [("slurm", "slurm", "thesis.yaml", 900), ("kubernetes", "kubernetes", None, 6)]
)
def test_cluster_profiles_dry_run_the_dag(tmp_path, profile, plugin, config, min_shards):
    """The pinned plugins are installed (scripts/setup.sh), so a missing one fails here, never skips; the DAG
    dry-runs through the profile, and every job of the networks' rules, and no other, gets the profile's GPU."""
    import importlib

    importlib.import_module(f"snakemake_executor_plugin_{plugin}")
    configs = ["--configfile", str(ROOT / "profiles" / config)] if config else []
    out = dry_run_jobs("all", "--profile", str(ROOT / "profiles" / profile), *configs, cwd=tmp_path)
    counts = dict(re.findall(r"^(\w+)\s+(\d+)$", out, re.M))
    assert {"pretrain_backbone", "train", "predict", "rollout", "generate_grasps"} <= counts.keys(), counts
    if min_shards < 900:  # the default config trains 3 seeds: the copies' jobs are listed too
        assert {"train_seed", "predict_seed"} <= counts.keys(), counts
    assert int(counts["rollout"]) == int(counts["generate_grasps"]) >= min_shards  # one job per shard
    jobs = job_resources(out)
    listed = {}
    for rule, _ in jobs:
        listed[rule] = listed.get(rule, 0) + 1
    assert listed == {r: int(n) for r, n in counts.items() if r != "total"}, "one job block per job"
    assert_gpu_reaches_the_networks_only(jobs, GPU_KEYS[profile])
