"""The DAG through the Snakemake CLI: lint, dry runs of every profile, and the smoke profile end to end.

The end-to-end run grows with the pipeline: it runs `all` on profiles/smoke.yaml in a temporary folder
with 2 cores, checks every rule's artifacts, reruns (nothing to do), and compares every Parquet table with a
`--cores 1` run of the same config (timing columns excepted): the seed, not the scheduler, decides.
"""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest
import yaml
from snakemake.utils import update_config

from pipeline import __version__
from pipeline.config import validate_config
from pipeline.core.formats import read_metadata
from pipeline.core.mcap import mcap_summary
from pipeline.grasping.evaluative import multiview as MV
from pipeline.sim import rollout as R
from pipeline.sim import stages as SS
from tests.conftest import ROOT, run_snakemake, workflow_dag
from tests.helpers.tables import assert_same_table

dag = workflow_dag()  # workflow/rules/dag/, the rules' helper functions

pytestmark = pytest.mark.dag
SMOKE = str(ROOT / "profiles" / "smoke.yaml")


def smoke_config() -> dict:
    """config.yaml updated by profiles/smoke.yaml as Snakemake merges them, validated (defaults filled)."""
    config = yaml.safe_load((ROOT / "config.yaml").read_text())
    update_config(config, yaml.safe_load(Path(SMOKE).read_text()))
    return validate_config(config)


def expected_tables(config: dict) -> dict[str, list[str]]:
    """The Parquet tables each target family writes under results/ for `config` (the rule files' output paths)."""
    learned = dag.chop_datasets(config)
    infer, retrieve, classify = (
        dag.chop_eval_datasets(config, f"{k}_datasets") for k in ("infer", "retrieve", "classify")
    )
    return {
        "shapes": [f"shapes/{d}/images.parquet" for d in config["shapes"]["datasets"]],
        "chop": [f"chop/{d}/{t}.parquet" for d in learned for t in ("layer1", "layer1_images")]
        + [f"chop/{d}/layers/layer1/{t}.parquet" for d in learned for t in ("modes", "parts")]
        + [f"chop/{d}/vocabulary/{t}.parquet" for d in learned for t in ("parts", "modes", "realisations")],
        "chop_eval": [f"chop/{d}/{t}.parquet" for d in infer for t in ("inference", "inference_edges")]
        + [f"chop/{d}/retrieval.parquet" for d in retrieve]
        + [f"chop/{d}/{t}.parquet" for d in classify for t in ("classification", "classification_summary")]
        + (["chop/classification_summary.parquet"] if classify else [])
        + [f"chop/growth/{e}.parquet" for e in config["chop_eval"]["growth"]["experiments"]]
        + ["chop/or_ablation.parquet"],
        "objects": ["objects/objects.parquet", "objects/decomposition.parquet", "shapes/objects/images_large.parquet"],
        "sim": [
            f"grasping/{kind}/{split}/{shard}.parquet"
            for kind in ("scenes", "views", "candidates", "rollouts")
            for split, shard in dag.sim_shards(config)
        ],
        "grasping": [
            "grasping/demos.parquet",
            "grasping/demo_attempts.parquet",
            "grasping/demo_views.parquet",
            "grasping/gm/summary.parquet",
        ]
        + (["grasping/evaluation/generative.parquet"] if config["sim"]["candidate_source"] == "gm" else [])
        + [
            f"grasping/baseline/{kind}/test/{shard}.parquet"
            for kind in ("candidates", "rollouts")
            for split, shard in dag.sim_shards(config)
            if split == "test" and dag.baseline_enabled(config)
        ],
        "evaluative": [f"grasping/dataset/{s}{t}.parquet" for s in dag.SIM_SPLITS for t in ("", "_views", "_summary")]
        + [f"grasping/models/{m}_log.parquet" for m in dag.evaluative_models(config)]
        + [f"grasping/predictions/{m}/test.parquet" for m in dag.evaluative_models(config)]
        + [f"grasping/evaluation/{t}.parquet" for t in ("simulation", "confusion", "top_grasp", "rank_curve")],
    }


def may_be_empty(rel: str, config: dict, results: Path) -> bool:
    """Tables that are empty by design: rejected external meshes when none are configured, the outputs of a
    mining step that found no parts (its status.json says so), and a network's validation predictions when the
    dataset's validation part is empty (the smoke profile's one training scene per shard leaves no scene for it)."""
    if rel == "objects/rejected.parquet":
        return not config["objects"]["external"]["csv"]
    if re.match(r"grasping/predictions/(seeds/[0-9]+/)?[^/]+/val\.parquet$", rel):
        parts = pq.read_table(results / "grasping/dataset/train.parquet", columns=["part"]).column("part")
        return "val" not in set(parts.to_pylist())
    step = re.match(r"(chop/[^/]+/layers/layer\d+)/(parts|realisations|projections)\.parquet$", rel)
    if step:
        return json.loads((results / step.group(1) / "status.json").read_text()).get("n_parts", 0) == 0
    return False


def test_lint_is_clean(tmp_path):
    proc = run_snakemake("--lint", cwd=ROOT)
    assert "Congratulations" in proc.stdout + proc.stderr


@pytest.mark.parametrize(
    "profile", [None, "smoke.yaml"]
)  # thesis.yaml: tests/reporting/test_scale.py, tests/workflow/test_cluster.py
def test_dry_run_builds_the_dag(tmp_path, profile):
    args = ["-n", "--cores", "2", "all"]
    if profile:
        args += ["--configfile", str(ROOT / "profiles" / profile)]
    proc = run_snakemake(*args, cwd=tmp_path)
    assert "prepare_shapes" in proc.stdout
    # the Section 6.3 hybrid is part of `all`: one job over mnist_rot and animals
    assert re.search(r"^hybrid\s+1$", proc.stdout, re.M) and "random CNN on mnist_rot animals" in proc.stdout


def threaded_rules() -> list[str]:
    """The rules whose `threads:` is a config value (capped by --cores), `use rule` copies included: the only jobs
    whose work --cores can reach. Every other rule runs one thread whatever --cores is."""
    text = "".join(p.read_text() for p in sorted((ROOT / "workflow" / "rules").glob("*.smk")))
    blocks = re.split(r"^(?=(?:use )?rule \w+)", text, flags=re.M)
    found = {
        m.group(1) for b in blocks if (m := re.match(r"rule (\w+):", b)) and re.search(r"^    threads: (?!1$)", b, re.M)
    }
    found |= {m.group(2) for b in blocks if (m := re.match(r"use rule (\w+) as (\w+)", b)) and m.group(1) in found}
    return sorted(found)


@pytest.fixture(scope="module")
def smoke_runs(tmp_path_factory):
    two = tmp_path_factory.mktemp("cores2")
    first = run_snakemake("--cores", "2", "all", "--configfile", SMOKE, cwd=two)
    again = run_snakemake("--cores", "2", "all", "--configfile", SMOKE, cwd=two)
    # The --cores 1 run: a copy of the run whose threaded jobs, and everything downstream of them, run again with
    # one thread (Part I and the objects, single-threaded either way, are not redone: that halves its cost).
    one = tmp_path_factory.mktemp("cores1") / "run"
    shutil.copytree(two, one, symlinks=True)
    redo = run_snakemake("--cores", "1", "all", "--configfile", SMOKE, "--forcerun", *threaded_rules(), cwd=one)
    return two, one, first, again, redo


def tables(folder: Path) -> dict[str, Path]:
    return {str(p.relative_to(folder)): p for p in sorted((folder / "results").rglob("*.parquet"))}


def test_smoke_dag_writes_every_artifact(smoke_runs):
    two = smoke_runs[0]
    config, results = smoke_config(), two / "results"
    for name in config["shapes"]["datasets"]:
        assert (results / "shapes" / name / "contact_sheet.png").stat().st_size > 1000, name
        assert (two / "logs" / "shapes" / f"{name}.log").read_text().count("wrote") >= 1, name
    written = {str(p.relative_to(results)) for p in results.rglob("*.parquet")}
    for family, names in expected_tables(config).items():
        assert names, f"{family}: the smoke profile builds no table"
        missing = sorted(set(names) - written)
        assert not missing, f"{family}: missing tables {missing}"

    # every table of every family, the intermediate ones (mining steps, candidates, ...) included
    bad, hashes = [], set()
    for rel in sorted(written):
        path = results / rel
        schema, meta = pq.read_schema(path), read_metadata(path)
        hashes.add(meta.get("config_hash"))
        if not len(schema.names):
            bad.append(f"{rel}: no columns")
        if pq.read_metadata(path).num_rows == 0 and not may_be_empty(rel, config, results):
            bad.append(f"{rel}: no rows")
        if not (meta.get("seed") and meta.get("config_hash") and meta.get("version") == __version__):
            bad.append(f"{rel}: pipeline metadata {meta}")
    assert not bad, "\n".join(bad)
    assert len(hashes) == 1, f"one run, one config: config hashes {hashes}"
    for split, shard in dag.sim_shards(config):  # every rollout shard: its statistics and a non-empty MCAP log
        rel = f"grasping/rollouts/{split}/{shard}"
        assert read_metadata(results / f"{rel}.parquet")["summary"], rel
        assert sum(mcap_summary(results / f"{rel}.mcap").values()) > 0, rel


def assert_grasps_succeed_and_every_outcome_is_counted(two: Path) -> None:
    """Across every grasp the smoke DAG executes (GM's training and test rollouts, the random source's, the trial's
    picks) at least one succeeds, and every outcome reaches the tables counted from it: the dataset keeps exactly
    the counted, not dropped ones with their labels, Table 5.2's counts are the rollouts'. The demonstrator (the
    same executor, scripted grasps) lifts something too. Measured here: 1 success of 24 executed (GM training),
    32 of the demonstrator's 64 attempts."""
    res = two / "results" / "grasping"

    def cat(pattern: str) -> pd.DataFrame:
        return pd.concat([pd.read_parquet(p) for p in sorted(res.glob(pattern))], ignore_index=True)

    rollouts = {"gm_train": cat("rollouts/train/*.parquet"), "gm_test": cat("rollouts/test/*.parquet"),
                "random_test": cat("baseline/rollouts/test/*.parquet"), "trial": cat("paired/shards/*[0-9].parquet")}  # fmt: skip
    for name, r in rollouts.items():
        assert len(r) and set(r["outcome"]) <= set(R.OUTCOMES), (name, set(r["outcome"]))
        assert (r["success"] == (r["outcome"] == "success")).all(), name
        flagged = r["table_collision"] | r["start_contact"] | r["outcome"].isin(["unstable", "invalid"])
        assert (r["counted"] == ~flagged).all(), name
    assert sum(int(r["success"].sum()) for r in rollouts.values()) >= 1, "no executed grasp succeeds"
    demos = pd.read_parquet(res / "demo_attempts.parquet")
    assert demos["success"].sum() >= len(demos) // 4, demos["outcome"].value_counts()
    for split in ("train", "test"):
        r = rollouts[f"gm_{split}"]
        kept = r[r["counted"] & (r["outcome"] != "dropped")]
        g = pd.read_parquet(res / "dataset" / f"{split}.parquet")
        g = MV.own_views(g)[["scene_id", "candidate_id", "label"]]  # evaluative.train_views' extra rows left out
        j = g.merge(kept, on=["scene_id", "candidate_id"], how="outer", validate="one_to_one", indicator=True)
        assert (j["_merge"] == "both").all(), f"{split}: dataset rows are not exactly the kept rollouts"
        assert (j["label"] == j["success"].astype(int)).all(), split
        counts = json.loads(read_metadata(res / "dataset" / f"{split}.parquet")["counts"])
        assert (counts["executed"], counts["kept"]) == (len(r), len(kept)), (split, counts)
    total = pd.read_parquet(res / "evaluation" / "generative.parquet").set_index("class_name").loc["Total"]
    for method, r in (("gm", rollouts["gm_test"]), ("random", rollouts["random_test"])):
        got = [int(total[f"{method}_{k}"]) for k in ("executed", "counted", "successes")]
        assert got == [len(r), int(r["counted"].sum()), int((r["counted"] & r["success"]).sum())], (method, got)


def test_smoke_grasps_succeed_and_every_outcome_is_counted(smoke_runs):
    assert_grasps_succeed_and_every_outcome_is_counted(smoke_runs[0])


def test_smoke_demonstrations_replayed_by_the_rollout_stage_lift_their_objects(smoke_runs, tmp_path):
    """The rollout stage's body (`stages.run_rollouts`: the scene built from its row and mesh, the candidate
    unpacked, the executor with the profile's timing and early exit) on the smoke run's own demonstrations: grasps
    that lifted their objects in the demonstrator lift them again. The smoke rollouts alone succeed too rarely to
    tell a broken stage (1 of 24); these succeed by construction (measured: 4 of 4, 3.5 s under load)."""
    two = smoke_runs[0]
    demos = pd.read_parquet(two / "results" / "grasping" / "demos.parquet")
    found = demos[demos["found"].astype(bool)].reset_index(drop=True)
    assert len(found) >= 2, demos["found"].tolist()
    cands = pd.DataFrame({"scene_id": found["scene_id"], "candidate_id": np.arange(len(found), dtype=np.int32),
                          "waypoints": found["waypoints"], "close_ctrl": found["close_ctrl"],
                          "grasp_type": found["grasp_type"], "source": "demo", "view": np.zeros(len(found), np.int32)})  # fmt: skip
    out = SS.run_rollouts(found, cands, smoke_config()["sim"], tmp_path / "replay.mcap", root=two)
    assert out["counted"].all() and (out["outcome"] == "success").mean() >= 0.75, out[["scene_id", "outcome"]]


def test_second_run_has_nothing_to_do(smoke_runs):
    _, _, _, again, _ = smoke_runs
    assert "Nothing to be done" in again.stdout + again.stderr


def test_tables_do_not_depend_on_cores(smoke_runs):
    two, one, _, _, redo = smoke_runs
    ran = set(re.findall(r"Rule: (\w+)", redo.stdout + redo.stderr))
    assert {"rollout", "demonstrate", "train", "paired_trial"} <= ran and "mine_layer" not in ran, sorted(ran)
    t2, t1 = tables(two), tables(one)
    assert t2.keys() == t1.keys()
    # The stage profile is the folder's cost history, not a result: the copy also holds the first run's report
    # benchmark, which the profile of the first run could not see (it runs before the report).
    for name in sorted(set(t2) - {"results/profile/stages.parquet"}):
        assert_same_table(t2[name], t1[name])


def _edges(mermaid: str) -> set[tuple[str, str]]:
    names = dict(re.findall(r"(id\d+)\[(\w+)\]", mermaid))
    return {(names[a], names[b]) for a, b in re.findall(r"(id\d+) --> (id\d+)", mermaid)} | {
        (n, n) for n in names.values()
    }


def test_readme_rule_graph_is_current(tmp_path):
    live = run_snakemake("--rulegraph", "mermaid-js", "--quiet", "all", cwd=tmp_path).stdout
    readme = (ROOT / "README.md").read_text()
    block = re.search(r"<!-- rulegraph:start.*?<!-- rulegraph:end -->", readme, re.S).group(0)
    assert _edges(block) == _edges(live), "README rule graph is stale: run bash scripts/rulegraph.sh"
