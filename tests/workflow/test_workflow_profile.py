"""The workflow profile (profiles/default/config.yaml): every run of this workflow reads it, it only tunes
Snakemake's scheduling (never what a job computes), and its re-evaluation timespan is longer than Snakemake's 1 s
default, whose timer chains kept the Snakemake process busy for most of a core late in the default DAG
(docs/architecture.md, "The Snakemake process"; benchmarks/bench_scheduler.py measures it)."""

from __future__ import annotations

import pytest
import yaml
from snakemake.settings.types import MaxJobsPerTimespan

from tests.conftest import ROOT, run_snakemake

pytestmark = pytest.mark.dag
PROFILE = ROOT / "profiles" / "default" / "config.yaml"
SCHEDULING_KEYS = {"max-jobs-per-timespan"}  # keys that change when jobs start, not what they write


def test_the_profile_only_tunes_scheduling():
    settings = yaml.safe_load(PROFILE.read_text())
    assert set(settings) <= SCHEDULING_KEYS, f"{PROFILE}: {sorted(set(settings) - SCHEDULING_KEYS)} is not scheduling"


def test_its_reevaluation_timespan_is_longer_than_snakemakes_default():
    limit = MaxJobsPerTimespan.parse_choice(yaml.safe_load(PROFILE.read_text())["max-jobs-per-timespan"])
    default = MaxJobsPerTimespan.parse_choice("100/1s")
    assert limit.timespan >= 5 * default.timespan
    assert limit.max_jobs / limit.timespan >= 10, "a cluster run may still submit 10 jobs a second"


def test_every_run_of_the_workflow_reads_it(tmp_path):
    proc = run_snakemake("-n", "--cores", "1", "results/shapes/animals/images.parquet", cwd=tmp_path)
    out = proc.stdout + proc.stderr
    assert "Using workflow specific profile" in out and "profiles/default" in out
