"""The DAG through the Snakemake CLI: lint, dry runs of every profile, and the smoke profile end to end.

The end-to-end run grows with the pipeline: it runs `all` on profiles/smoke.yaml in a temporary folder
with 2 cores, checks every rule's artifacts, reruns (nothing to do), and compares every Parquet table with a
`--cores 1` run of the same config (timing columns excepted): the seed, not the scheduler, decides.
"""

from __future__ import annotations

import re
from pathlib import Path

import pandas as pd
import pytest

from pipeline.core.io import read_metadata
from tests.conftest import ROOT, run_snakemake

pytestmark = pytest.mark.dag
SMOKE = str(ROOT / "profiles" / "smoke.yaml")
TIMING = re.compile(r"(time|seconds|_s$|_ms$|wall|elapsed|duration)")


def test_lint_is_clean(tmp_path):
    proc = run_snakemake("--lint", cwd=ROOT)
    assert "Congratulations" in proc.stdout + proc.stderr


@pytest.mark.parametrize("profile", [None, "smoke.yaml", "thesis.yaml"])
def test_dry_run_builds_the_dag(tmp_path, profile):
    args = ["-n", "--cores", "2", "all"]
    if profile:
        args += ["--configfile", str(ROOT / "profiles" / profile)]
    proc = run_snakemake(*args, cwd=tmp_path)
    assert "prepare_shapes" in proc.stdout


@pytest.fixture(scope="module")
def smoke_runs(tmp_path_factory):
    two = tmp_path_factory.mktemp("cores2")
    one = tmp_path_factory.mktemp("cores1")
    first = run_snakemake("--cores", "2", "all", "--configfile", SMOKE, cwd=two)
    again = run_snakemake("--cores", "2", "all", "--configfile", SMOKE, cwd=two)
    run_snakemake("--cores", "1", "all", "--configfile", SMOKE, cwd=one)
    return two, one, first, again


def tables(folder: Path) -> dict[str, Path]:
    return {str(p.relative_to(folder)): p for p in sorted((folder / "results").rglob("*.parquet"))}


def test_smoke_dag_writes_every_artifact(smoke_runs):
    two, _, first, _ = smoke_runs
    for name in ["animals", "mnist", "mnist_rot", "mnist_rbi", "convex"]:
        table = two / "results" / "shapes" / name / "images.parquet"
        assert table.exists() and (table.parent / "contact_sheet.png").stat().st_size > 1000
        meta = read_metadata(table)
        assert meta["seed"] and meta["config_hash"] and meta["version"]
        assert (two / "logs" / "shapes" / f"{name}.log").read_text().count("wrote") >= 1
    assert tables(two), "the smoke DAG wrote Parquet tables"


def test_second_run_has_nothing_to_do(smoke_runs):
    _, _, _, again = smoke_runs
    assert "Nothing to be done" in again.stdout + again.stderr


def test_tables_do_not_depend_on_cores(smoke_runs):
    two, one, _, _ = smoke_runs
    t2, t1 = tables(two), tables(one)
    assert t2.keys() == t1.keys()
    for name in t2:
        a, b = pd.read_parquet(t2[name]), pd.read_parquet(t1[name])
        keep = [c for c in a.columns if not TIMING.search(c)]
        pd.testing.assert_frame_equal(a[keep], b[keep], check_exact=True, obj=name)
        ma, mb = read_metadata(t2[name]), read_metadata(t1[name])
        assert (ma["seed"], ma["config_hash"]) == (mb["seed"], mb["config_hash"]), name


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
