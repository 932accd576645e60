"""The Snakemake process's own CPU while jobs wait for cores, with Snakemake's re-evaluation timers as they are and
with one pending at a time (workflow/rules/dag/scheduling.py, what common.smk installs), in the same run
(docs/architecture.md, "The Snakemake process").

A synthetic workflow shaped like this one's waiting phases: `--jobs` single-core jobs that each read the same
`--inputs` files (as sample_scenes and the rollouts read every object's model) and sleep `--seconds`, on 2 cores,
so that most jobs wait while two run. The jobs use no CPU; what is measured is the Snakemake process (its own
rusage, children included: the shells and sleeps add ~1 ms a job). Prints, per arm and repeat, the wall time, the
CPU seconds and the peak number of threads (one per pending timer, besides a fixed few), and the CPU ratio.

    .venv/bin/python benchmarks/bench_scheduler.py [--jobs 30] [--inputs 300] [--seconds 2]
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SNAKEMAKE = [sys.executable, "-m", "snakemake"]

SNAKEFILE = """
import sys
if config["single"]:
    sys.path[:0] = [{root!r}, {rules!r}]  # the repository (pipeline) and workflow/rules (dag)
    import dag
    from snakemake.scheduling.job_scheduler import JobScheduler
    dag.single_reevaluation(JobScheduler)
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
ARMS = {"snakemake": 0, "one timer": 1}


def run_once(folder: Path, arm: str) -> dict:
    """One run of the synthetic workflow from empty outputs: wall s, CPU s of the Snakemake process, peak threads."""
    for sub in ("out", "bench", ".snakemake"):
        shutil.rmtree(folder / sub, ignore_errors=True)
    cmd = [*SNAKEMAKE, "all", "--cores", "2", "-q", "--config", f"single={ARMS[arm]}"]
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, cwd=folder, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    peak, done = [0], threading.Event()

    def watch() -> None:
        while not done.wait(0.5):
            try:
                peak[0] = max(peak[0], len(os.listdir(f"/proc/{proc.pid}/task")))
            except FileNotFoundError:
                return

    threading.Thread(target=watch, daemon=True).start()
    err = proc.stderr.read()  # read before reaping: a full pipe would block Snakemake
    _, status, usage = os.wait4(proc.pid, 0)  # the child's own rusage, which Popen.wait does not give
    wall = time.perf_counter() - t0
    done.set()
    proc.returncode = code = os.waitstatus_to_exitcode(status)
    if code != 0:
        raise SystemExit(f"snakemake failed ({code}): {err[-2000:]}")
    return {"arm": arm, "wall_s": wall, "cpu_s": usage.ru_utime + usage.ru_stime, "peak_threads": peak[0]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=30)
    ap.add_argument("--inputs", type=int, default=300)
    ap.add_argument("--seconds", type=float, default=2.0)
    ap.add_argument("--repeats", type=int, default=2)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="bench_scheduler_") as tmp:
        folder = Path(tmp)
        text = SNAKEFILE.format(root=str(ROOT), rules=str(ROOT / "workflow" / "rules"), inputs=args.inputs, jobs=args.jobs,
                                seconds=args.seconds)  # fmt: skip
        (folder / "Snakefile").write_text(text)
        (folder / "in").mkdir()
        for k in range(args.inputs):  # existing inputs: only the waiting jobs are scheduled
            (folder / "in" / f"{k}.txt").write_text(str(k))
        rows = [run_once(folder, arm) for _ in range(args.repeats) for arm in ARMS]  # alternated: load hits both
    print(f"{args.jobs} jobs of {args.seconds:g} s on 2 cores, each reading {args.inputs} files")
    print(f"{'arm':>10} {'wall s':>8} {'CPU s':>8} {'peak threads':>13}")
    for r in rows:
        print(f"{r['arm']:>10} {r['wall_s']:8.1f} {r['cpu_s']:8.2f} {r['peak_threads']:13d}")
    cpu = {arm: sum(r["cpu_s"] for r in rows if r["arm"] == arm) for arm in ARMS}
    print(f"Snakemake process CPU, as is / one timer: {cpu['snakemake'] / cpu['one timer']:.2f} x")


if __name__ == "__main__":
    main()
