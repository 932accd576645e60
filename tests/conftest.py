"""Shared fixtures: the repository root, a helper that runs the Snakemake CLI, the workflow's `dag` module with
stand-ins for Snakemake's `rules`, a one-torch-thread fixture and one simulation executor per test module."""

from __future__ import annotations

import os

# Before anything imports mujoco: headless EGL, or MuJoCo picks GLFW and GL tests skip.
os.environ.setdefault("MUJOCO_GL", "egl")
import importlib
import subprocess
import sys
from pathlib import Path
from types import ModuleType, SimpleNamespace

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


def workflow_dag() -> ModuleType:
    """workflow/rules/dag/, the rules' helper functions (a plain package beside the rule files, one module per rule
    file; every function as `dag.<name>`)."""
    if str(ROOT / "workflow" / "rules") not in sys.path:
        sys.path.insert(0, str(ROOT / "workflow" / "rules"))
    return importlib.import_module("dag")


class Output(SimpleNamespace):
    """A rule's named outputs: attributes, and iterable like Snakemake's."""

    def __iter__(self):
        return iter(vars(self).values())


def rule(**output) -> SimpleNamespace:
    """A stand-in for `rules.<name>` with these named outputs."""
    return SimpleNamespace(output=Output(**output))


@pytest.fixture
def one_torch_thread():
    """One torch thread: on a shared 2-core machine more threads contend and make these tests slower."""
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.fixture(scope="module")
def executor():
    """A two-thread rollout executor (pipeline.sim.rollout), shared by a module's tests: its worker pool starts once."""
    from pipeline.sim import rollout as R

    with R.Executor(nthread=2) as ex:
        yield ex
