"""Comparing the Parquet tables of two runs, timing columns excepted: the check behind "same config and seed,
same tables, whatever `--cores` or executor" and behind a restructuring that changes no behaviour.

`python -m tests.helpers.tables RUN_A RUN_B` compares every table under two run folders' `results/` and prints one
line per table that differs (and the tables only one run has); it exits 1 when any differs.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

import pandas as pd

from pipeline.core.formats import read_metadata, read_parquet

#: the columns that measure time (or peak memory, results/profile's peak_rss_mb): they differ from run to run,
#: everything else is compared exactly
TIMING = re.compile(r"(time|seconds|_s$|_ms$|wall|elapsed|duration|rss)")


def assert_same_table(a: Path, b: Path, *, metadata: bool = True, drop: tuple[str, ...] = ()) -> None:
    """Two Parquet files hold the same table (timing columns and `drop` excepted), exactly; with `metadata`, the
    same seed and config hash."""
    ta, tb = read_parquet(a), read_parquet(b)
    keep = [c for c in ta.columns if not TIMING.search(c) and c not in drop]
    pd.testing.assert_frame_equal(ta[keep], tb[[c for c in keep if c in tb.columns]], check_exact=True, obj=str(a))
    if metadata:
        ma, mb = read_metadata(a), read_metadata(b)
        assert (ma["seed"], ma["config_hash"]) == (mb["seed"], mb["config_hash"]), a


def run_tables(run: Path) -> dict[str, Path]:
    """Every Parquet table of a run folder, by its path relative to the folder."""
    return {str(p.relative_to(run)): p for p in sorted((Path(run) / "results").rglob("*.parquet"))}


def compare_runs(a: Path, b: Path, drop: tuple[str, ...] = ()) -> list[str]:
    """One line per difference between two runs' tables (metadata not compared: a config change moves its hash)."""
    ta, tb = run_tables(a), run_tables(b)
    out = [f"only in {a}: {n}" for n in sorted(ta.keys() - tb.keys())]
    out += [f"only in {b}: {n}" for n in sorted(tb.keys() - ta.keys())]
    for name in sorted(ta.keys() & tb.keys()):
        try:
            assert_same_table(ta[name], tb[name], metadata=False, drop=drop)
        except AssertionError as err:
            out.append(f"{name}: {str(err).splitlines()[0]}")
    return out


if __name__ == "__main__":
    a, b, *drop = sys.argv[1:]
    problems = compare_runs(Path(a), Path(b), tuple(drop))
    n = len(run_tables(Path(a)))
    print("\n".join(problems) or f"{n} tables identical (timing columns aside)")
    sys.exit(1 if problems else 0)
