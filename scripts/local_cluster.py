#!/usr/bin/env python3
"""A one-machine stand-in for a cluster without a shared filesystem, for `snakemake --executor cluster-generic`.

    snakemake --executor cluster-generic \
        --cluster-generic-submit-cmd "python scripts/local_cluster.py submit" \
        --cluster-generic-status-cmd "python scripts/local_cluster.py status" -j 4 all

`submit JOBSCRIPT` starts the job as its own detached process and prints its id (the job's folder). That process
builds a FRESH working copy in `.snakemake/local-cluster/<jobid>/work`: the workflow code (Snakefile, config.yaml,
workflow/, pipeline/, profiles/) and the job's declared inputs, nothing else; runs Snakemake's jobscript there
(its `cd`, `--snakefile`, `--configfiles` and input paths pointed at the copy); then copies back only the declared
outputs and logs, the job's benchmark file and Snakemake's metadata records. A file the job wrote that it did not
declare fails the job, and an undeclared input is missing from the copy, so the job fails there too: a DAG that
runs this way has self-contained jobs (docs/scale.md). `status JOBID` prints running, success or failed.

Job properties come from the JSON that Snakemake embeds in every jobscript (`snakemake.utils.read_job_properties`).
"""

from __future__ import annotations

import argparse
import fnmatch
import json
import os
import shlex
import shutil
import subprocess
import sys
import uuid
from pathlib import Path

import yaml

CODE = ("Snakefile", "config.yaml", "workflow", "pipeline", "profiles")  # the workflow code every job gets
# Written by a job but not in the job properties: Snakemake's own records and the rule's benchmark file.
ALLOWED_EXTRA = (".snakemake/", "benchmarks/")
IGNORE = shutil.ignore_patterns("__pycache__", "*.pyc")
# The workflow's own answers to "which checkpoint outputs does every job see" and "which undeclared files may a
# rule write" (--share, --allow add to them).
SETTINGS = Path(__file__).resolve().parent.parent / "profiles" / "cluster-generic-local" / "local_cluster.yaml"


def read_properties(jobscript: Path) -> dict:
    """The job properties JSON in the jobscript's `# properties = {...}` line (as snakemake.utils does)."""
    for line in jobscript.read_text().splitlines():
        if line.startswith("# properties = "):
            return json.loads(line[len("# properties = ") :])
    raise SystemExit(f"local_cluster: no job properties in {jobscript}")


def submit(args: list[str]) -> None:
    """Copy the jobscript to a job folder, start the job detached, print the job's id (its folder)."""
    parser = argparse.ArgumentParser(prog="local_cluster.py submit")
    parser.add_argument("--share", action="append", default=[], help="glob of checkpoint outputs every job sees")
    parser.add_argument("--allow", action="append", default=[], help="RULE=GLOB: undeclared files RULE may write")
    parser.add_argument("jobscript")
    opts = parser.parse_args(args)
    if SETTINGS.exists():
        settings = yaml.safe_load(SETTINGS.read_text()) or {}
        opts.share, opts.allow = settings.get("share", []) + opts.share, settings.get("allow", []) + opts.allow
    jobscript = opts.jobscript
    props = read_properties(Path(jobscript))
    base = Path(os.environ.get("LOCAL_CLUSTER_DIR", ".snakemake/local-cluster")).resolve()
    jobdir = base / f"{props['rule']}-{props['jobid']}-{uuid.uuid4().hex[:8]}"
    jobdir.mkdir(parents=True)
    shutil.copy(jobscript, jobdir / "jobscript.sh")
    (jobdir / "options.json").write_text(json.dumps({"share": opts.share, "allow": opts.allow}))
    with open(jobdir / "job.out", "wb") as out:
        subprocess.Popen(
            [sys.executable, __file__, "run", str(jobdir)],
            stdout=out,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            start_new_session=True,  # its own process group: not killed with the submit command
        )
    print(jobdir)


def status(args: list[str]) -> None:
    state = Path(args[-1]) / "status"
    print(state.read_text().strip() if state.exists() else "running")


def _copy(src: Path, dst: Path) -> None:
    dst.parent.mkdir(parents=True, exist_ok=True)
    if src.is_dir():
        shutil.copytree(src, dst, dirs_exist_ok=True, ignore=IGNORE)
    elif src.exists():
        shutil.copy2(src, dst)  # keep mtimes: Snakemake compares them


def rewrite(script: str, workdir: Path, code: Path, work: Path, copied: set[tuple[str, ...]]) -> str:
    """The jobscript's command run in `work`: `cd` there, and the paths of the copied code and inputs under `code`
    (first components `copied`) pointed at the copy."""
    lines = []
    for line in script.splitlines():
        if line.startswith("cd ") and "snakemake" in line:
            words = shlex.split(line)
            assert Path(words[1]) == workdir, (words[1], workdir)
            out = [words[0], str(work)]
            for w in words[2:]:
                p = Path(w)
                if p.is_absolute() and p.is_relative_to(code) and (p.relative_to(code).parts[:1] in copied):
                    w = str(work / p.relative_to(code))
                out.append(w if w in ("&&", "||") else shlex.quote(w))
            line = " ".join(out)
        lines.append(line)
    return "\n".join(lines) + "\n"


def files_under(folder: Path) -> set[str]:
    return {str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_file() or p.is_symlink()}


def run(args: list[str]) -> None:
    """Build the fresh copy, run the job there, copy back its declared outputs; write `status` last."""
    jobdir = Path(args[-1])
    opts = json.loads((jobdir / "options.json").read_text())
    text = (jobdir / "jobscript.sh").read_text()
    props = read_properties(jobdir / "jobscript.sh")
    cd = next(line for line in text.splitlines() if line.startswith("cd ") and "snakemake" in line)
    words = shlex.split(cd)
    workdir, snakefile = Path(words[1]), Path(words[words.index("--snakefile") + 1])
    code, work = snakefile.parent, jobdir / "work"
    ok = False
    try:
        for name in CODE:
            _copy(code / name, work / name)
        before = files_under(work)
        abs_inputs = [f for f in props["input"] if Path(f).is_absolute() and Path(f).is_relative_to(code)]
        for f in props["input"]:
            p = Path(f)
            if p.is_absolute():
                if p.is_relative_to(code):  # vendored resources: into the copy at the same relative place
                    _copy(p, work / p.relative_to(code))
                continue  # elsewhere on the machine: read in place, like a cluster's read-only software tree
            _copy(workdir / p, work / p)
        # Snakemake evaluates a checkpoint-dependent input function again inside the job, and takes a checkpoint
        # as done only when all its outputs exist: the checkpoints' outputs travel with every job, as they
        # would on a storage-plugin cluster.
        for pattern in opts["share"]:
            for p in workdir.glob(pattern):
                if p.is_file():
                    _copy(p, work / p.relative_to(workdir))
        inputs = files_under(work) - before
        copied = {(name,) for name in CODE} | {Path(f).relative_to(code).parts[:1] for f in abs_inputs}
        (jobdir / "jobscript.run.sh").write_text(rewrite(text, workdir, code, work, copied))
        env = {**os.environ, "PYTHONPATH": str(work)}
        env.pop("SNAKEMAKE_PROFILE", None)
        rc = subprocess.call(["/bin/sh", str(jobdir / "jobscript.run.sh")], cwd=work, env=env)
        declared = [Path(f) for f in props["output"] + props.get("log", [])]
        written = files_under(work) - before - inputs
        allowed = set()
        for d in declared:
            allowed |= {str(d)} | ({str(d / f) for f in files_under(work / d)} if (work / d).is_dir() else set())
        exempt = [g for r, _, g in (a.partition("=") for a in opts["allow"]) if r == props["rule"]]
        undeclared = sorted(
            f
            for f in written - allowed
            if not f.startswith(ALLOWED_EXTRA) and not any(fnmatch.fnmatch(f, g) for g in exempt)
        )
        if undeclared:
            print(f"local_cluster: undeclared outputs of {props['rule']}: {undeclared}", flush=True)
        ok = rc == 0 and not undeclared
        # back: the declared outputs, logs, benchmark and metadata of a job that succeeded; the log of one that failed
        for f in sorted(written if ok else written & {str(p) for p in declared[len(props["output"]) :]}):
            if not f.startswith(".snakemake/") or f.startswith(".snakemake/metadata/"):
                _copy(work / f, workdir / f)
        (jobdir / "undeclared.json").write_text(json.dumps(undeclared))
    finally:
        if ok and not os.environ.get("LOCAL_CLUSTER_KEEP"):
            shutil.rmtree(work, ignore_errors=True)
        (jobdir / "status").write_text("success\n" if ok else "failed\n")


if __name__ == "__main__":
    {"submit": submit, "status": status, "run": run}[sys.argv[1]](sys.argv[2:])
