"""Shared fixtures: the repository root and a helper that runs the Snakemake CLI."""

from __future__ import annotations

import os

# Before anything imports mujoco: headless EGL, or MuJoCo picks GLFW and GL tests skip.
os.environ.setdefault("MUJOCO_GL", "egl")
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SNAKEMAKE = [sys.executable, "-m", "snakemake"]


def run_snakemake(*args: str, cwd: Path = ROOT, check: bool = True, timeout: int = 1800) -> subprocess.CompletedProcess:
    """Run `snakemake -s <root>/Snakefile ...` in `cwd`; on failure show its output."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    env.setdefault("MUJOCO_GL", "egl")
    cmd = [*SNAKEMAKE, "-s", str(ROOT / "Snakefile"), "-d", str(cwd), *args]
    proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    if check and proc.returncode != 0:
        raise AssertionError(
            f"{' '.join(args)} failed ({proc.returncode}):\n{proc.stdout[-4000:]}\n{proc.stderr[-6000:]}"
        )
    return proc


@pytest.fixture(scope="session")
def root() -> Path:
    return ROOT
