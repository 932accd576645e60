"""A scene stage depends on its own split's part of the catalogue (dag.split_object_inputs, dag.split_digest):
adding a test object reruns the test-side stages only, never the training side (docs/objects.md, "Reruns")."""

import re

import pytest
import trimesh
import yaml

from pipeline.objects import classes as OC


@pytest.mark.dag
@pytest.mark.slow
def test_a_new_test_object_reruns_only_test_scenes(tmp_path):
    from tests.conftest import ROOT, run_snakemake

    (tmp_path / "ext").mkdir()
    (tmp_path / "ext" / "objects.csv").write_text("file,class,split\n")
    counts = {c: 0 for c in OC.CLASSES} | {"box": 2}
    overlay = {"objects": {"counts": counts, "test_fraction": 0.5,
                           "external": {"folder": "ext", "csv": "ext/objects.csv"}}}  # fmt: skip
    (tmp_path / "overlay.yaml").write_text(yaml.safe_dump(overlay))
    targets = ["results/grasping/scenes/train/0.parquet", "results/grasping/scenes/test/0.parquet"]
    args = [*targets, "--cores", "2", "--configfile", str(ROOT / "profiles" / "smoke.yaml"),
            str(tmp_path / "overlay.yaml")]  # fmt: skip

    def ran(proc) -> list[str]:
        return sorted(re.findall(r"Rule: (\w+)", proc.stdout + proc.stderr))

    first = run_snakemake(*args, cwd=tmp_path)
    assert ran(first).count("sample_scenes") == 2, first.stderr[-3000:]
    box = trimesh.creation.box([0.05, 0.06, 0.08])
    (tmp_path / "ext" / "block.obj").write_text(trimesh.exchange.obj.export_obj(box))
    (tmp_path / "ext" / "objects.csv").write_text("file,class,split\nblock.obj,box,test\n")  # the user adds one
    second = run_snakemake(*args, cwd=tmp_path)
    log = second.stdout + second.stderr
    assert "decompose_mesh" in ran(second) and ran(second).count("sample_scenes") == 1, log[-3000:]
    assert "sampling scenes of test shard 0" in log and "sampling scenes of train" not in log, log[-3000:]
    assert "Nothing to be done" in run_snakemake(*args, "-n", cwd=tmp_path).stdout
