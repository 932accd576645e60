"""`pip install .` gives every subpackage and the config schema: the wheel built from the tree holds them, and the
package imported from that wheel alone (outside the checkout) loads the schema and validates a config."""

from __future__ import annotations

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

from conftest import ROOT


def _packages(root: Path) -> set[str]:
    return {str(p.parent.relative_to(root)).replace("/", ".") for p in (root / "pipeline").rglob("__init__.py")}


def test_wheel_installs_every_subpackage_and_the_schema(tmp_path):
    src = tmp_path / "src"
    src.mkdir()
    for name in ("pyproject.toml", "README.md", "requirements.txt", "requirements-cluster.txt"):
        shutil.copy(ROOT / name, src / name)
    shutil.copytree(ROOT / "pipeline", src / "pipeline", ignore=shutil.ignore_patterns("__pycache__"))
    cmd = [
        sys.executable,
        "-m",
        "pip",
        "wheel",
        "-q",
        "--no-deps",
        "--no-build-isolation",
        str(src),
        "-w",
        str(tmp_path),
    ]
    subprocess.run(cmd, check=True, cwd=tmp_path, capture_output=True, timeout=300)
    (wheel,) = tmp_path.glob("*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    modules = {str(p.relative_to(ROOT)) for p in (ROOT / "pipeline").rglob("*.py") if "__pycache__" not in p.parts}
    assert modules <= names, sorted(modules - names)
    assert "pipeline/schemas/config.schema.yaml" in names

    site = tmp_path / "site"
    zipfile.ZipFile(wheel).extractall(site)
    assert _packages(site) == _packages(ROOT)
    code = (
        "import pipeline, pipeline.grasping.evaluative, pipeline.reporting.report\n"
        "from pipeline.config import validate_config\n"
        "from pipeline.core.config import SCHEMA_PATH\n"
        f"assert str(SCHEMA_PATH).startswith(r'{site}'), SCHEMA_PATH\n"
        "print(validate_config({})['seed'], pipeline.__file__)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, env={"PYTHONPATH": str(site), "PATH": ""}, capture_output=True,
        text=True, timeout=120,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr[-3000:]
    assert str(site) in out.stdout
