"""Where the time goes: a per-stage profile of a run from its Snakemake benchmark files (docs/architecture.md,
"Where the time goes"; the report's section of that name).

Every rule that does work writes one benchmark TSV per job under the run's `benchmarks/results/` (Snakemake's
format: columns s, h:m:s, max_rss, max_vms, max_uss, max_pss, io_in, io_out, mean_load, cpu_time). A file's rule,
the profile's *stage*, comes from its path: `<rule>/<wildcards>.tsv` or `<rule>.tsv` (generate_grasps/train_0.tsv
is a job of generate_grasps), except the few rules whose files sit under a family folder, which
`pipeline.reporting.scale.BENCH_FILES` names (objects/decompose/<id>.tsv is decompose_mesh). Per stage the profile
sums wall and CPU seconds over its jobs, takes the largest peak RSS, and gives each stage's share of the total wall
and CPU time; `markdown` and `figure` render it.

Design decisions:
- A file is one job's last run. Snakemake rewrites a job's file only when the job runs, so in a run folder where
  only some jobs were re-run the others' files are older: the table says so with each stage's oldest and newest file
  mtime (UTC). The profile of a folder is "every job's latest measurement", not "this invocation".
- A file that is empty, has no row, lacks the columns s / cpu_time / max_rss, or whose `s` is not a number is
  *counted*, not fatal: the stage's `malformed` column counts it, its seconds are left out of every sum, and the
  Markdown lists each such file with the reason. A profile is a diagnostic written after every result exists; one
  truncated file (a full disk, a copy cut short) should not fail the report that follows it. `read_benchmarks`
  gives the per-file reasons for a caller that prefers to fail.
- A file with several rows (Snakemake's `repeat()`) counts its last row, as `scale.read_benchmark` does.
- `NA` in cpu_time or max_rss (a job too short for psutil to sample) is a missing value, not a malformed file:
  the sums skip it.

CLI: `python -m pipeline.reporting.profile BENCH_DIR --out DIR` writes DIR/stages.parquet, stages.md, stages.png
for any run folder (BENCH_DIR: the run's `benchmarks/` or `benchmarks/results/`).
"""

from __future__ import annotations

import argparse
import fnmatch
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import pandas as pd
import pyarrow as pa

from pipeline.reporting.scale import BENCH_FILES

NEEDED = ("s", "cpu_time", "max_rss")
# One row per stage. Column names keep the run-to-run measurements recognisable as
# such (tests/helpers/tables.py leaves them out when it compares two runs' tables).
SCHEMA = pa.schema(
    [
        ("stage", pa.string()),
        ("jobs", pa.int64()),  # benchmark files that parsed
        ("malformed", pa.int64()),  # files that did not (left out of the sums)
        ("wall_s", pa.float64()),
        ("cpu_s", pa.float64()),
        ("peak_rss_mb", pa.float64()),  # the largest max_rss over the stage's jobs
        ("wall_share", pa.float64()),  # of the total over all stages; the shares sum to 1
        ("cpu_time_share", pa.float64()),
        ("oldest_mtime", pa.string()),  # UTC, ISO 8601: the stage's jobs were last run between these two
        ("newest_mtime", pa.string()),
    ]
)
# legacy folders: the glob (relative to benchmarks/results) of each rule whose files are not under <rule>/
ALIASES = {rule: pat.replace("{key}", "*") for rule, pat in BENCH_FILES.items()}


def stage_of(rel: str | Path) -> str:
    """The stage (rule) of a benchmark file from its path relative to benchmarks/results."""
    rel = Path(rel).as_posix()
    for rule, pattern in ALIASES.items():
        if fnmatch.fnmatchcase(rel, pattern):
            return rule
    head, _, rest = rel.partition("/")
    return head if rest else Path(head).stem


def bench_root(folder: str | Path) -> Path:
    """`folder` itself, or its results/ when given a run's benchmarks/ that holds only that."""
    folder = Path(folder)
    sub = folder / "results"
    return sub if sub.is_dir() and not any(folder.glob("*.tsv")) else folder


def _read_one(path: Path) -> tuple[dict[str, float], str]:
    """(the last row's numbers, "") or ({}, why the file is malformed)."""
    try:
        df = pd.read_csv(path, sep="\t")
    except pd.errors.EmptyDataError:
        return {}, "empty file"
    except (pd.errors.ParserError, UnicodeDecodeError) as err:
        return {}, f"unreadable ({type(err).__name__})"
    missing = [c for c in NEEDED if c not in df.columns]
    if missing:
        return {}, f"missing column(s) {', '.join(missing)}"
    if df.empty:
        return {}, "no row"
    row = pd.to_numeric(df[list(NEEDED)].iloc[-1], errors="coerce")
    if pd.isna(row["s"]):
        return {}, f"s is not a number ({df['s'].iloc[-1]!r})"
    return {"wall_s": row["s"], "cpu_s": row["cpu_time"], "peak_rss_mb": row["max_rss"]}, ""


def read_benchmarks(folder: str | Path) -> pd.DataFrame:
    """One row per benchmark file under `folder` (see `bench_root`): path (relative), stage, wall_s, cpu_s,
    peak_rss_mb, mtime (UTC), error ("" when the file parsed, else why not)."""
    root = bench_root(folder)
    rows = []
    for path in sorted(root.rglob("*.tsv")):
        values, error = _read_one(path)
        rel = path.relative_to(root).as_posix()
        mtime = datetime.fromtimestamp(path.stat().st_mtime, tz=UTC)
        rows.append({"path": rel, "stage": stage_of(rel), **values, "mtime": mtime, "error": error})
    cols = ["path", "stage", "wall_s", "cpu_s", "peak_rss_mb", "mtime", "error"]
    return pd.DataFrame(rows, columns=cols).astype({"wall_s": float, "cpu_s": float, "peak_rss_mb": float})


def summarise(jobs: pd.DataFrame) -> pd.DataFrame:
    """Per stage (`SCHEMA`): jobs, malformed files, wall and CPU seconds summed, peak RSS, shares, mtimes; by stage
    name (a row order that does not change from run to run: `markdown` and `figure` sort by wall time)."""
    if jobs.empty:
        return pd.DataFrame({f.name: pd.Series(dtype=f.type.to_pandas_dtype()) for f in SCHEMA})
    ok = jobs["error"].eq("")
    g = jobs.assign(ok=ok, bad=~ok).groupby("stage", sort=False)
    # a malformed file's numbers are NaN already; min_count=0 keeps a stage of only malformed files at 0 s
    out = g.agg(
        jobs=("ok", "sum"),
        malformed=("bad", "sum"),
        wall_s=("wall_s", "sum"),
        cpu_s=("cpu_s", "sum"),
        peak_rss_mb=("peak_rss_mb", "max"),
        oldest=("mtime", "min"),
        newest=("mtime", "max"),
    ).reset_index()
    for col, share in (("wall_s", "wall_share"), ("cpu_s", "cpu_time_share")):
        total = out[col].sum()
        out[share] = out[col] / total if total > 0 else 0.0
    fmt = "%Y-%m-%dT%H:%M:%SZ"
    out["oldest_mtime"] = out.pop("oldest").dt.strftime(fmt)
    out["newest_mtime"] = out.pop("newest").dt.strftime(fmt)
    out = out.sort_values("stage", ignore_index=True)
    return out.astype({"jobs": "int64", "malformed": "int64"})[SCHEMA.names]


def by_wall(table: pd.DataFrame) -> pd.DataFrame:
    """The stages, largest wall time first (ties by name)."""
    return table.sort_values(["wall_s", "stage"], ascending=[False, True], ignore_index=True)


def _mb(x: float) -> str:
    return "-" if pd.isna(x) else f"{x:,.0f}"


def markdown(table: pd.DataFrame, jobs: pd.DataFrame | None = None, title: str = "Where the time goes") -> str:
    """The profile as Markdown: one row per stage, a total, and the malformed files of `jobs` (if given)."""
    lines = [
        f"## {title}",
        "",
        "Summed over each stage's jobs from their Snakemake benchmark files. A job that was not re-run keeps the file"
        " of its last run: mtimes (UTC) say when the stage's jobs last ran.",
        "",
        "| stage | jobs | wall s | CPU s | peak RSS MB | wall share | CPU share | last run (oldest - newest) |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: | --- |",
    ]
    for r in by_wall(table).itertuples(index=False):
        bad = f" (+{r.malformed} malformed)" if r.malformed else ""
        when = r.oldest_mtime if r.oldest_mtime == r.newest_mtime else f"{r.oldest_mtime} - {r.newest_mtime}"
        lines.append(
            f"| {r.stage} | {r.jobs}{bad} | {r.wall_s:,.1f} | {r.cpu_s:,.1f} | {_mb(r.peak_rss_mb)} | {100 * r.wall_share:.1f} % "
            f"| {100 * r.cpu_time_share:.1f} % | {when} |"
        )
    if table.empty:
        lines.append("| (no benchmark files) | 0 | 0 | 0 | - | - | - | - |")
    else:
        lines.append(
            f"| **total** | {int(table.jobs.sum())} | {table.wall_s.sum():,.1f} | {table.cpu_s.sum():,.1f} "
            f"| {_mb(table.peak_rss_mb.max())} | 100 % | 100 % | |"
        )
    bad = jobs[jobs["error"].ne("")] if jobs is not None else jobs
    if bad is not None and not bad.empty:
        lines += ["", "Malformed benchmark files (left out of the sums):", ""]
        lines += [f"- {p}: {e}" for p, e in zip(bad["path"], bad["error"])]
    return "\n".join(lines) + "\n"


def figure(table: pd.DataFrame, title: str = "Where the time goes") -> Any:
    """Horizontal bars, wall and CPU seconds per stage, the largest wall time at the top."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = by_wall(table).iloc[::-1]  # barh draws the first row at the bottom
    y = range(len(t))
    fig, ax = plt.subplots(figsize=(8, 1.5 + 0.28 * max(1, len(t))))
    ax.barh([i + 0.2 for i in y], t["wall_s"], height=0.4, label="wall s", color="#4477aa")
    ax.barh([i - 0.2 for i in y], t["cpu_s"], height=0.4, label="CPU s", color="#ee6677")
    ax.set_yticks(list(y), t["stage"])
    ax.set_xlabel("seconds, summed over the stage's jobs")
    ax.set_title(title)
    ax.legend(loc="lower right")
    ax.grid(axis="x", alpha=0.3)
    return fig


def profile(folder: str | Path) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(per-stage table, per-file rows) of the benchmark files under `folder`."""
    jobs = read_benchmarks(folder)
    return summarise(jobs), jobs


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pipeline.reporting.profile", description=__doc__.split("\n")[0])
    ap.add_argument("bench", help="a run's benchmarks/ (or benchmarks/results/) folder")
    ap.add_argument("--out", required=True, help="folder for stages.parquet, stages.md, stages.png")
    args = ap.parse_args(argv)
    from pipeline.core.formats import save_figure, write_parquet
    from pipeline.core.tables import write_markdown

    if not Path(args.bench).is_dir():
        ap.error(f"{args.bench}: not a folder")
    table, jobs = profile(args.bench)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    write_parquet(table, out / "stages.parquet", SCHEMA)
    write_markdown(markdown(table, jobs), out / "stages.md")
    save_figure(figure(table), out / "stages.png")
    print(markdown(table, jobs), end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
