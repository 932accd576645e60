"""The Snakemake process's own CPU while jobs wait for cores, at Snakemake's default re-evaluation timespan (1 s)
and at the workflow profile's (profiles/default/config.yaml), in the same run (docs/architecture.md, "The
Snakemake process").

A synthetic workflow shaped like this one's waiting phases: `--jobs` single-core jobs that each read the same
`--inputs` files (as sample_scenes and the rollouts read every object's model) and sleep `--seconds`, on 2 cores,
so that most jobs wait while two run. The jobs use no CPU; what is measured is the Snakemake process (its
rusage, children included: the shells and sleeps add ~1 ms a job). Prints, per timespan, the wall time, the CPU
seconds and the peak number of threads, and the CPU ratio default / profile.

    .venv/bin/python benchmarks/bench_scheduler.py [--jobs 40] [--inputs 300] [--seconds 3]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parent.parent
SNAKEMAKE = [sys.executable, "-m", "snakemake"]

SNAKEFILE = """
N_IN, N_JOBS, SECONDS = {inputs}, {jobs}, {seconds}
rule all:
    input: expand("out/{{i}}.txt", i=range(N_JOBS))
rule job:
    input: expand("in/{{k}}.txt", k=range(N_IN))
    output: "out/{{i}}.txt"
    threads: 1
    benchmark: "bench/{{i}}.tsv"
    shell: "sleep {{SECONDS}}; touch {{output}}"
"""


def profile_timespan() -> str:
    """The workflow profile's `max-jobs-per-timespan` (the value every run of this workflow uses)."""
    return yaml.safe_load((ROOT / "profiles" / "default" / "config.yaml").read_text())["max-jobs-per-timespan"]


def run_once(folder: Path, timespan: str) -> dict:
    """One run of the synthetic workflow from empty outputs: wall s, CPU s of the Snakemake process tree, peak
    threads of the Snakemake process."""
    for sub in ("out", "bench", ".snakemake"):
        subprocess.run(["rm", "-rf", str(folder / sub)], check=True)
    cmd = [*SNAKEMAKE, "--cores", "2", "--max-jobs-per-timespan", timespan, "--workflow-profile", "none", "-q", "all"]
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, cwd=folder, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    peak, done = [0], threading.Event()

    def watch() -> None:  # the threads of the Snakemake process: one per pending re-evaluation timer
        while not done.wait(0.5):
            try:
                peak[0] = max(peak[0], len(os.listdir(f"/proc/{proc.pid}/task")))
            except FileNotFoundError:
                return

    watcher = threading.Thread(target=watch, daemon=True)
    watcher.start()
    err = proc.stderr.read()  # read before reaping: a full pipe would block Snakemake
    _, status, usage = os.wait4(proc.pid, 0)  # the child's own rusage (Popen.wait would not give it)
    wall = time.perf_counter() - t0
    done.set()
    code = os.waitstatus_to_exitcode(status)
    proc.returncode = code
    if code != 0:
        raise SystemExit(f"snakemake failed ({code}): {err[-2000:]}")
    return {"timespan": timespan, "wall_s": wall, "cpu_s": usage.ru_utime + usage.ru_stime, "peak_threads": peak[0]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=40)
    ap.add_argument("--inputs", type=int, default=300)
    ap.add_argument("--seconds", type=float, default=3.0)
    args = ap.parse_args()
    ours = profile_timespan()
    with tempfile.TemporaryDirectory(prefix="bench_scheduler_") as tmp:
        folder = Path(tmp)
        (folder / "Snakefile").write_text(SNAKEFILE.format(inputs=args.inputs, jobs=args.jobs, seconds=args.seconds))
        (folder / "in").mkdir()
        for k in range(args.inputs):  # existing inputs: only the waiting jobs are scheduled
            (folder / "in" / f"{k}.txt").write_text(str(k))
        rows = [run_once(folder, ts) for ts in ("100/1s", ours, "100/1s", ours)]  # alternated: load hits both
    print(f"{args.jobs} jobs of {args.seconds:g} s on 2 cores, each reading {args.inputs} files")
    print(f"{'timespan':>10} {'wall s':>8} {'CPU s':>8} {'peak threads':>13}")
    for r in rows:
        print(f"{r['timespan']:>10} {r['wall_s']:8.1f} {r['cpu_s']:8.2f} {r['peak_threads']:13d}")
    base = sum(r["cpu_s"] for r in rows if r["timespan"] == "100/1s")
    new = sum(r["cpu_s"] for r in rows if r["timespan"] == ours)
    print(f"Snakemake CPU, default / profile ({ours}): {base / new:.2f} x")


if __name__ == "__main__":
    main()
