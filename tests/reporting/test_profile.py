"""Where the time goes (pipeline.reporting.profile): known answers on synthetic benchmark files, the stage of each
path, malformed files counted and named, the CLI, the workflow script and the report's section."""

from __future__ import annotations

import runpy
import signal
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest

from pipeline.core.formats import read_parquet
from pipeline.reporting import profile as pr
from pipeline.reporting.scale import BENCH_COLUMNS
from tests.conftest import ROOT


def _bench(path: Path, wall: float, cpu: float | str, rss: float | str) -> Path:
    """A Snakemake benchmark TSV of one job."""
    path.parent.mkdir(parents=True, exist_ok=True)
    row = [wall, "0:00:00", rss, 0, 0, 0, 0, 0, 50, cpu]
    path.write_text("\t".join(BENCH_COLUMNS) + "\n" + "\t".join(map(str, row)) + "\n")
    return path


@pytest.fixture
def run(tmp_path) -> Path:
    """A run's benchmarks/: two generate_grasps shards, one rollout shard, a top-level rule, a legacy path."""
    res = tmp_path / "benchmarks" / "results"
    _bench(res / "generate_grasps" / "train_0.tsv", 10.0, 8.0, 100.0)
    _bench(res / "generate_grasps" / "train_1.tsv", 30.0, 20.0, 300.0)
    _bench(res / "rollout" / "test_0.tsv", 50.0, 62.0, 200.0)
    _bench(res / "demonstrate.tsv", 8.0, 6.0, 50.0)
    _bench(res / "objects" / "decompose" / "can_00.tsv", 2.0, 4.0, 20.0)
    return tmp_path / "benchmarks"


def test_shards_of_one_stage_sum_and_shares_sum_to_one(run):
    table, jobs = pr.profile(run)
    assert len(jobs) == 5 and jobs["error"].eq("").all()
    t = table.set_index("stage")
    g = t.loc["generate_grasps"]
    assert (g.jobs, g.malformed, g.wall_s, g.cpu_s, g.peak_rss_mb) == (2, 0, 40.0, 28.0, 300.0)
    assert t.loc["decompose_mesh", "jobs"] == 1 and t.loc["demonstrate", "cpu_s"] == 6.0
    # totals: wall 100 s, CPU 100 s
    assert g.wall_share == pytest.approx(0.40) and g.cpu_time_share == pytest.approx(0.28)
    assert t.loc["rollout", "wall_share"] == pytest.approx(0.50) and t.loc["rollout", "cpu_time_share"] == 0.62
    assert table.wall_share.sum() == pytest.approx(1.0) and table.cpu_time_share.sum() == pytest.approx(1.0)
    assert list(table.stage) == sorted(table.stage), "the table by stage: the same row order in every run"
    assert list(pr.by_wall(table).stage) == ["rollout", "generate_grasps", "demonstrate", "decompose_mesh"]
    md = pr.markdown(table, jobs)
    assert md.index("| rollout |") < md.index("| generate_grasps |") < md.index("| decompose_mesh |")
    assert list(table.columns) == pr.SCHEMA.names


@pytest.mark.parametrize(
    "rel, stage",
    [
        ("generate_grasps/train_0.tsv", "generate_grasps"),
        ("generate_baseline/test_1.tsv", "generate_baseline"),
        ("mine_layer/animals_layer3.tsv", "mine_layer"),
        ("report.tsv", "report"),
        ("objects/make_objects.tsv", "make_objects"),
        ("objects/decompose/mug_04.tsv", "decompose_mesh"),
        ("shapes/objects.tsv", "object_silhouettes"),
    ],
)
def test_the_stage_is_the_rule_the_path_names(rel, stage):
    assert pr.stage_of(rel) == stage


def test_malformed_files_are_counted_named_and_left_out_of_the_sums(run):
    res = run / "results"
    (res / "rollout" / "train_0.tsv").write_text("")  # empty
    (res / "rollout" / "train_1.tsv").write_text("\t".join(BENCH_COLUMNS) + "\n")  # header, no row
    (res / "rollout" / "train_2.tsv").write_text("s\th:m:s\n5\t0:00:05\n")  # no cpu_time, max_rss
    (res / "rollout" / "train_3.tsv").write_text("\t".join(BENCH_COLUMNS) + "\nx\t0\t0\t0\t0\t0\t0\t0\t0\t0\n")
    _bench(res / "rollout" / "train_4.tsv", 20.0, "NA", "NA")  # too short for psutil: a measurement, not malformed
    table, jobs = pr.profile(run)
    r = table.set_index("stage").loc["rollout"]
    assert (r.jobs, r.malformed, r.wall_s, r.cpu_s, r.peak_rss_mb) == (2, 4, 70.0, 62.0, 200.0)
    assert table.wall_share.sum() == pytest.approx(1.0)
    why = dict(zip(jobs.path, jobs.error))
    assert why["rollout/train_0.tsv"] == "empty file" and why["rollout/train_1.tsv"] == "no row"
    assert why["rollout/train_2.tsv"] == "missing column(s) cpu_time, max_rss"
    assert why["rollout/train_3.tsv"].startswith("s is not a number") and why["rollout/train_4.tsv"] == ""
    md = pr.markdown(table, jobs)
    assert "| rollout | 2 (+4 malformed) | 70.0 | 62.0 | 200 |" in md
    assert "- rollout/train_0.tsv: empty file" in md and "- rollout/train_2.tsv: missing column(s)" in md


def test_markdown_has_a_total_and_the_mtimes(run):
    table, jobs = pr.profile(run)
    md = pr.markdown(table, jobs)
    assert "| **total** | 5 | 100.0 | 100.0 | 300 | 100 % | 100 % | |" in md
    assert "| generate_grasps | 2 | 40.0 | 28.0 | 300 | 40.0 % | 28.0 % |" in md
    assert table.oldest_mtime.str.match(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ$").all()
    assert "last run" in md and "not re-run" in md


def test_an_empty_folder_gives_an_empty_table(tmp_path):
    table, jobs = pr.profile(tmp_path)
    assert table.empty and jobs.empty and list(table.columns) == pr.SCHEMA.names
    assert "(no benchmark files)" in pr.markdown(table, jobs)


def test_cli_profiles_a_run_folder(run, tmp_path):
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "pipeline.reporting.profile", str(run), "--out", str(out)],
                          cwd=ROOT, capture_output=True, text=True, check=True, timeout=120)  # fmt: skip
    assert "| generate_grasps | 2 |" in proc.stdout
    assert read_parquet(out / "stages.parquet").set_index("stage").loc["generate_grasps", "wall_s"] == 40.0
    assert (out / "stages.md").read_text() == proc.stdout
    assert (out / "stages.png").read_bytes()[:4] == b"\x89PNG"


class _Named(list):
    pass


def test_workflow_script_writes_the_rules_outputs(run, tmp_path, monkeypatch):
    out = tmp_path / "results" / "profile"
    files = {"table": "stages.parquet", "markdown": "stages.md", "figure": "stages.png"}
    output = _Named(str(out / f) for f in files.values())  # Snakemake's named list of outputs
    output.__dict__.update({k: str(out / f) for k, f in files.items()})
    smk = SimpleNamespace(config={"seed": 3}, threads=1, log=[str(tmp_path / "logs" / "stage_profile.log")],
                          params=SimpleNamespace(bench=str(run / "results")), output=output)  # fmt: skip
    monkeypatch.setattr(sys, "excepthook", sys.excepthook)  # Stage installs its own: restored after the test
    term = signal.getsignal(signal.SIGTERM)
    try:
        runpy.run_path(str(ROOT / "workflow" / "scripts" / "stage_profile.py"), init_globals={"snakemake": smk})
    finally:
        signal.signal(signal.SIGTERM, term)
    assert read_parquet(out / "stages.parquet").stage.tolist() == sorted(["rollout", "generate_grasps", "demonstrate",
                                                                          "decompose_mesh"])  # fmt: skip
    assert "| **total** | 5 |" in (out / "stages.md").read_text() and (out / "stages.png").exists()


def test_report_has_the_where_the_time_goes_section(run, tmp_path):
    from pipeline.reporting.report import build_report

    res = tmp_path / "results"
    (res / "profile").mkdir(parents=True)
    table, jobs = pr.profile(run)
    (res / "profile" / "stages.md").write_text(pr.markdown(table, jobs))
    (res / "profile" / "stages.png").write_bytes(b"\x89PNG fake")
    page = build_report(res, res / "report" / "index.html", "t").read_text()
    assert "<h2 id='stime'>Where the time goes</h2>" in page and "href='#stime'" in page
    assert "<td>generate_grasps</td><td>2</td><td>40.0</td>" in page and "../profile/stages.png" in page


def test_a_file_of_several_rows_counts_its_last(tmp_path):
    path = _bench(tmp_path / "train" / "em1.tsv", 99.0, 99.0, 999.0)
    path.write_text(path.read_text() + "\t".join(map(str, [7.0, "0:00:07", 70.0, 0, 0, 0, 0, 0, 50, 5.0])) + "\n")
    r = pr.summarise(pr.read_benchmarks(tmp_path)).iloc[0]
    assert (r.stage, r.jobs, r.wall_s, r.cpu_s, r.peak_rss_mb) == ("train", 1, 7.0, 5.0, 70.0)


def test_two_runs_of_the_same_jobs_give_the_same_table_timings_aside(run, tmp_path):
    """tests/helpers/tables.py compares every table of two runs (the `--cores` and cluster checks): the profile's
    measured columns are left out, its stages and job counts are compared."""
    from pipeline.core.formats import write_parquet
    from tests.helpers.tables import assert_same_table

    other = tmp_path / "other" / "benchmarks"
    for p in (run / "results").rglob("*.tsv"):
        _bench(other / "results" / p.relative_to(run / "results"), 1.5, 2.5, 9.0)
    a, b = (
        write_parquet(pr.profile(r)[0], tmp_path / f"{n}.parquet", pr.SCHEMA) for n, r in (("a", run), ("b", other))
    )
    assert_same_table(a, b, metadata=False)
