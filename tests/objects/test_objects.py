"""The procedural object set (Section 5.4): classes, recipes, catalogue, external mesh import and silhouettes
(pipeline/objects/)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
import trimesh
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.core.formats import write_parquet
from pipeline.objects import classes as OC
from pipeline.objects import external as EXT
from pipeline.objects import objectset as OS
from pipeline.objects import recipes as REC
from pipeline.objects import silhouettes as SIL

N_VARIANTS = 5  # the most templates any class cycles through


@pytest.mark.parametrize("cls", OC.CLASSES)
def test_every_class_is_a_valid_solid(cls):
    """Watertight, positive volume, fits the 0.25 m cube at scale 1.1, stands on z = 0, one body."""
    for i in range(N_VARIANTS):
        mesh, variant = REC.generate(cls, i, seed=1000 + i)
        assert mesh.is_watertight and mesh.is_winding_consistent, (cls, i, variant)
        assert mesh.volume > 0
        assert mesh.body_count == 1
        assert np.max(mesh.extents) * 1.1 <= 0.25
        assert np.max(mesh.extents) > 0.04  # realistic, graspable sizes, not crumbs
        assert mesh.bounds[0, 2] == pytest.approx(0.0, abs=1e-9)
        assert np.allclose((mesh.bounds[0, :2] + mesh.bounds[1, :2]) / 2, 0, atol=1e-9)


def test_generation_is_deterministic_and_varied():
    a, va = REC.generate("mug", 3, seed=42)
    b, vb = REC.generate("mug", 3, seed=42)
    assert va == vb and np.array_equal(a.vertices, b.vertices)
    dims = {tuple(np.round(REC.generate("bottle", i, seed=i)[0].extents, 4)) for i in range(10)}
    assert len(dims) == 10  # ten bottles, ten shapes
    variants = {REC.generate("mug", i, seed=i)[1] for i in range(12)}
    assert len(variants) >= 6  # bodies x handles, not one template rescaled


def test_class_sizes_are_realistic():
    """Reference sizes within a hand's reach: a few known-answer ranges (metres)."""
    ball = REC.generate("ball", 0, 1)[0]
    assert 0.062 < ball.extents[0] < 0.071  # tennis ball, 6.5-6.9 cm
    can = REC.generate("can", 0, 1)[0]  # soda can
    assert 0.06 < can.extents[0] < 0.07 and 0.105 < can.extents[2] < 0.13
    fork = REC.generate("fork", 0, 1)[0]
    assert fork.extents[2] > 0.14 and fork.extents[1] < 0.012  # long along z, thin
    mug = REC.generate("mug", 0, 1)[0]
    assert mug.extents[0] > mug.extents[1]  # the handle sticks out along +x


def test_hollow_vessels_hold_less_than_their_hull():
    for cls in ("mug", "cup", "bowl", "teacup", "jug", "pan"):
        mesh = REC.generate(cls, 0, 7)[0]
        assert mesh.volume < 0.5 * mesh.convex_hull.volume, cls


def _load_profile(name):
    from snakemake.utils import update_config

    from pipeline.config import validate_config

    config = yaml.safe_load(open("config.yaml"))
    if name:
        update_config(config, yaml.safe_load(open(f"profiles/{name}.yaml")))
    return validate_config(config)


def test_thesis_profile_is_the_thesis_split(root, monkeypatch):
    """Section 5.4: 294 objects, 250 train over all 20 classes, 44 test over 19; class sizes 1..25."""
    monkeypatch.chdir(root)
    cfg = _load_profile("thesis")["objects"]
    counts = cfg["counts"]
    assert sum(counts.values()) == 294 and min(counts.values()) == 1 and max(counts.values()) == 25
    specs = OS.plan(counts, cfg["test_fraction"], 0)
    train = [s for s in specs if s.split == "train"]
    test = [s for s in specs if s.split == "test"]
    assert len(train) == 250 and len({s.class_name for s in train}) == 20
    assert len(test) == 44 and len({s.class_name for s in test}) == 19
    assert len({s.object_id for s in specs}) == 294 and len({s.seed for s in specs}) == 294


@pytest.mark.parametrize("profile", [None, "smoke"])
def test_every_profile_trains_on_every_class_it_has(root, monkeypatch, profile):
    monkeypatch.chdir(root)
    cfg = _load_profile(profile)["objects"]
    specs = OS.plan(cfg["counts"], cfg["test_fraction"], 1)
    present = {c for c, n in cfg["counts"].items() if n > 0}
    assert {s.class_name for s in specs if s.split == "train"} == present
    assert any(s.split == "test" for s in specs)


@settings(max_examples=60, deadline=None)
@given(st.dictionaries(st.sampled_from(OC.CLASSES), st.integers(0, 30), min_size=1), st.floats(0.0, 0.5))
def test_test_counts_keep_training_for_every_class(counts, fraction):
    n_test = OS.test_counts(counts, fraction)
    for c, n in counts.items():
        assert 0 <= n_test[c] <= max(n - 1, 0)  # at least one object of every class trains
        if n >= 2 and sum(counts.values()) * fraction >= 0.5 and sum(n_test.values()):
            assert n_test[c] >= 1


def test_plan_is_stable_when_other_classes_change():
    a = {s.object_id: s for s in OS.plan({"mug": 4, "can": 3}, 0.2, 5)}
    b = {s.object_id: s for s in OS.plan({"mug": 4, "can": 9, "box": 2}, 0.2, 5)}
    assert all(a[k].seed == b[k].seed for k in a if k.startswith("mug"))


def test_make_objects_catalogue_and_load_catalog(tmp_path):
    objs = OS.make_objects({"mug": 2, "fork": 1, "dustpan": 1}, 0.3, 3, results=str(tmp_path))
    cat = objs.catalog
    assert list(cat.columns) == OS.CATALOG_SCHEMA.names
    row = cat.set_index("object_id").loc["fork_00"]
    assert row.placement == "in_water_cup" and (row.weight_min_g, row.weight_max_g) == (40, 80)
    assert cat.set_index("object_id").loc["mug_00"].placement == "random"
    assert cat.set_index("object_id").loc["dustpan_00"].split == "train"
    assert set(cat.split) == {"train", "test"}
    path = write_parquet(cat, tmp_path / "objects.parquet", OS.CATALOG_SCHEMA)
    back = OS.load_catalog(path)
    assert back.object_id.tolist() == cat.object_id.tolist()
    write_parquet(cat.drop(columns=["placement"]), tmp_path / "bad.parquet")
    with pytest.raises(ValueError, match="placement"):
        OS.load_catalog(tmp_path / "bad.parquet")


def test_table_5_1_and_placements():
    assert OC.WEIGHT_RANGES_G["teapot"] == (500, 800) and OC.WEIGHT_RANGES_G["bottle"] == (30, 70)
    assert all(lo < hi for lo, hi in OC.WEIGHT_RANGES_G.values())
    assert OC.placement_rule("cup") == "random" and OC.placement_rule("scissors") == "in_water_cup"
    assert OC.placement_rule("bottle") == "upright_turn"


# ----------------------------------------------------------------------------------------------
# External meshes: repaired or rejected with a reason, never silently wrong
# ----------------------------------------------------------------------------------------------
def _external(tmp_path, files: dict[str, str | bytes], rows: list[tuple[str, str, str]]):
    folder = tmp_path / "meshes"
    folder.mkdir()
    for name, content in files.items():
        (folder / name).write_bytes(content if isinstance(content, bytes) else content.encode())
    csv = tmp_path / "meshes.csv"
    pd.DataFrame(rows, columns=["file", "class", "split"]).to_csv(csv, index=False)
    return {row["file"]: (mesh, reason) for row, mesh, reason in EXT.import_external(folder, csv)}


def _obj(mesh: trimesh.Trimesh) -> str:
    return trimesh.exchange.obj.export_obj(mesh, include_normals=False, include_texture=False)


def test_external_good_and_repairable_meshes_import(tmp_path):
    good = trimesh.creation.box([0.06, 0.05, 0.12])
    holed = trimesh.creation.box([0.05, 0.05, 0.05])
    holed = trimesh.Trimesh(holed.vertices, holed.faces[:-1], process=False)  # one triangle missing
    flipped = trimesh.creation.icosphere(2, 0.03)
    flipped = trimesh.Trimesh(flipped.vertices, flipped.faces[:, ::-1], process=False)  # inside out
    stl = trimesh.exchange.stl.export_stl(trimesh.creation.cylinder(0.03, 0.1))
    out = _external(tmp_path, {"good.obj": _obj(good), "holed.obj": _obj(holed), "flipped.obj": _obj(flipped),
                               "can.stl": stl},
                    [("good.obj", "box", "train"), ("holed.obj", "box", "test"), ("flipped.obj", "ball", "train"),
                     ("can.stl", "can", "train")])  # fmt: skip
    for name, (mesh, reason) in out.items():
        assert reason == "" and mesh.is_watertight and mesh.volume > 0, (name, reason)
        assert mesh.bounds[0, 2] == pytest.approx(0)
    assert out["flipped.obj"][0].volume == pytest.approx(4 / 3 * np.pi * 0.03**3, rel=0.05)


def test_external_bad_meshes_are_rejected_with_reasons(tmp_path):
    # (a non-manifold fin and a box in millimetres are now repaired: tests/objects/test_mesh_robustness.py)
    a = trimesh.creation.box([0.05, 0.05, 0.05])
    nan = trimesh.creation.box([0.05, 0.05, 0.05])
    lines = _obj(nan).splitlines()
    k = next(i for i, line in enumerate(lines) if line.startswith("v "))
    lines[k] = "v nan 0.0 0.0"
    nan_text = "\n".join(lines) + "\n"
    mm = trimesh.creation.box([6000.0, 5000.0, 12000.0])  # too large even in millimetres: rejected, with the hint
    big = trimesh.creation.box([0.5, 0.4, 0.3])  # metres, but no hand grasps it
    tiny = trimesh.creation.box([0.004, 0.004, 0.004])
    open_sheet = trimesh.creation.box([0.05, 0.05, 0.05])
    open_sheet = trimesh.Trimesh(open_sheet.vertices, open_sheet.faces[:6], process=False)  # half the faces gone
    out = _external(tmp_path, {"big.obj": _obj(big), "empty.obj": b"", "nan.obj": nan_text, "mm.obj": _obj(mm),
                               "tiny.obj": _obj(tiny), "open.obj": _obj(open_sheet), "junk.stl": b"solid x\nnot stl",
                               "cls.obj": _obj(a)},
                    [("big.obj", "box", "train"), ("empty.obj", "box", "train"), ("nan.obj", "box", "train"),
                     ("mm.obj", "box", "train"), ("tiny.obj", "box", "train"), ("open.obj", "box", "train"),
                     ("junk.stl", "box", "train"), ("missing.obj", "box", "train"), ("cls.obj", "chair", "train")])  # fmt: skip
    reasons = {name: reason for name, (mesh, reason) in out.items()}
    assert all(out[n][0] is None for n in out), reasons
    assert "too large" in reasons["big.obj"] and "millimetres" not in reasons["big.obj"]
    assert "empty" in reasons["empty.obj"]
    assert "NaN" in reasons["nan.obj"]
    assert "too large" in reasons["mm.obj"] and "millimetres" in reasons["mm.obj"]
    assert "too small" in reasons["tiny.obj"]
    assert "watertight" in reasons["open.obj"] and "not repairable" in reasons["open.obj"]
    assert reasons["junk.stl"]  # unreadable or empty, with a reason
    assert "not found" in reasons["missing.obj"]
    assert "unknown class" in reasons["cls.obj"]


def test_make_objects_records_rejections(tmp_path):
    folder = tmp_path / "m"
    folder.mkdir()
    (folder / "ok.obj").write_text(_obj(trimesh.creation.box([0.05, 0.06, 0.07])))
    (folder / "bad.obj").write_text("")
    csv = tmp_path / "m.csv"
    csv.write_text("file,class,split\nok.obj,box,test\nbad.obj,box,train\n")
    objs = OS.make_objects({"box": 1}, 0.0, 1, external={"folder": str(folder), "csv": str(csv)})
    assert "ext_ok" in set(objs.catalog.object_id)
    assert objs.catalog.set_index("object_id").loc["ext_ok", "source"] == "external"
    assert objs.rejected.file.tolist() == ["bad.obj"] and "empty" in objs.rejected.reason[0]


# ----------------------------------------------------------------------------------------------
# Silhouettes
# ----------------------------------------------------------------------------------------------
def test_sphere_silhouette_is_a_disc():
    sphere = trimesh.creation.icosphere(4, 0.05)
    small, big = SIL.silhouettes(sphere, 0.3, 0.4, [28, 128])
    assert set(np.unique(big)) <= {0, 255} and big.dtype == np.uint8
    frac = (big > 0).mean()
    assert frac == pytest.approx(np.pi / 4 * (1 - 2 * 0.08) ** 2, rel=0.03)
    assert (small > 0).mean() == pytest.approx(frac, rel=0.1)


def test_box_silhouette_is_filled_from_any_view():
    box = trimesh.creation.box([0.1, 0.05, 0.02])
    for az, el in SIL.silhouette_views(8, [0, 45, 89]):
        img = SIL.silhouette(box, az, el, 64)
        assert (img > 0).mean() > 0.05
        # solid: no holes inside the outer contour
        import cv2

        n, labels = cv2.connectedComponents((img == 0).astype(np.uint8))
        assert n == 2  # background only (one component)


def test_silhouette_dataset_table(tmp_path):
    objs = OS.make_objects({"mug": 1, "fork": 1}, 0.0, 2)
    views = SIL.silhouette_views(4, [0, 30])
    small, large = SIL.silhouette_dataset(objs.catalog, objs.meshes, views, [28, 48])
    from pipeline.shapes.datasets import load_images, to_table

    path = write_parquet(to_table(small), tmp_path / "images.parquet")
    rows, images = load_images(path)
    assert images.shape == (16, 28, 28) and large.images.shape == (16, 48, 48)
    assert {"object_id", "view_azimuth", "view_elevation"} <= set(rows.columns)
    assert rows.label.tolist()[:8] == [OC.CLASSES.index("mug")] * 8
    assert (images.reshape(16, -1) > 0).any(axis=1).all()


def test_dag_helpers_read_the_checkpoint(tmp_path):
    from types import SimpleNamespace

    from tests.conftest import workflow_dag

    dag = workflow_dag()  # workflow/rules/dag/objects.py

    objs = OS.make_objects({"can": 2}, 0.5, 1)
    path = write_parquet(objs.catalog, tmp_path / "objects.parquet", OS.CATALOG_SCHEMA)
    checkpoints = SimpleNamespace(make_objects=SimpleNamespace(get=lambda: SimpleNamespace(
        output=SimpleNamespace(table=str(path)))))  # fmt: skip
    fn = dag.per_object(checkpoints, "results/objects/{object_id}/model.xml")
    assert fn(None) == ["results/objects/can_00/model.xml", "results/objects/can_01/model.xml"]
    assert dag.external_inputs({"objects": {"external": {"csv": None}}}) == []


def test_mesh_bundle_is_what_a_reader_of_the_written_file_sees(tmp_path):
    """meshes.parquet carries each object's OBJ text from the checkpoint to its decomposition: the mesh read from
    it is the mesh read from the mesh.obj written from it, its digest is the catalogue's, and a changed text is an
    error naming the object."""
    from pipeline.objects.meshes import load_mesh, text_digest, write_mesh_text

    objs = OS.make_objects({"mug": 1, "can": 1}, 0.0, 3)
    path = write_parquet(OS.mesh_bundle(objs), tmp_path / "meshes.parquet", OS.MESHES_SCHEMA)
    rows = OS.load_bundle(path, ["can_00"])
    assert rows.object_id.tolist() == ["can_00"] and rows.class_name.tolist() == ["can"]
    assert rows.mesh_sha256[0] == objs.catalog.set_index("object_id").loc["can_00", "mesh_sha256"]
    assert rows.mesh_sha256[0] == text_digest(rows.obj[0])
    for oid, mesh in OS.bundle_meshes(path).items():
        written = load_mesh(write_mesh_text(objs.texts[oid], tmp_path / f"{oid}.obj"))
        np.testing.assert_array_equal(mesh.vertices, written.vertices)
        np.testing.assert_array_equal(mesh.faces, written.faces)
        assert written.is_watertight
    with pytest.raises(ValueError, match=r"no mesh for \['box_00'\]"):
        OS.load_bundle(path, ["box_00"])
    bad = OS.mesh_bundle(objs)
    bad.loc[bad.object_id == "mug_00", "obj"] = bad.loc[bad.object_id == "mug_00", "obj"].str.replace("v 0", "v 1", n=1)
    with pytest.raises(ValueError, match="mesh of mug_00 does not match its digest"):
        OS.load_bundle(write_parquet(bad, tmp_path / "bad.parquet", OS.MESHES_SCHEMA))


def test_dag_catalog_value_and_external_inputs(tmp_path):
    """The decomposition's rerun key is the catalogue's digest ("" before the checkpoint ran); the external mesh
    files that exist are make_objects's inputs, a missing one is left to its recorded rejection."""
    from types import SimpleNamespace

    from snakemake.exceptions import IncompleteCheckpointException

    from tests.conftest import workflow_dag

    dag = workflow_dag()
    objs = OS.make_objects({"can": 2}, 0.5, 1)
    path = write_parquet(objs.catalog, tmp_path / "objects.parquet", OS.CATALOG_SCHEMA)
    done = SimpleNamespace(make_objects=SimpleNamespace(get=lambda: SimpleNamespace(
        output=SimpleNamespace(table=str(path)))))  # fmt: skip
    value = dag.catalog_value(done, "mesh_sha256")
    digests = objs.catalog.set_index("object_id")["mesh_sha256"]
    assert value(SimpleNamespace(object_id="can_01")) == digests["can_01"] != digests["can_00"]
    assert len(digests["can_01"]) == 64

    def incomplete():
        raise IncompleteCheckpointException(None, str(path))

    assert dag.catalog_value(SimpleNamespace(make_objects=SimpleNamespace(get=incomplete)), "mesh_sha256")(
        SimpleNamespace(object_id="can_01")) == ""  # fmt: skip
    (tmp_path / "a.obj").write_text(_obj(trimesh.creation.box([0.05, 0.05, 0.05])))
    csv = tmp_path / "ext.csv"
    csv.write_text("file,class,split\na.obj,box,train\nmissing.obj,box,test\n")
    ext = {"objects": {"external": {"csv": str(csv), "folder": str(tmp_path)}}}
    assert dag.external_inputs(ext) == [str(csv), str(tmp_path / "a.obj")]


@pytest.mark.dag
def test_only_changed_or_new_objects_are_decomposed_again(tmp_path):
    """A rerun of the checkpoint rewrites meshes.parquet, yet only an object whose mesh changed (here an external
    mesh edited in place) or that is new is decomposed again; the others keep their files and mtimes."""
    from tests.conftest import ROOT, run_snakemake

    box = trimesh.creation.box([0.05, 0.05, 0.08])
    (tmp_path / "ext").mkdir()
    (tmp_path / "ext" / "block.obj").write_text(_obj(box))
    (tmp_path / "ext" / "objects.csv").write_text("file,class,split\nblock.obj,box,train\n")
    counts = {c: 0 for c in OC.CLASSES} | {"can": 1, "bottle": 1}
    overlay = {"objects": {"counts": counts, "test_fraction": 0.0,
                           "external": {"folder": "ext", "csv": "ext/objects.csv"}}}  # fmt: skip
    (tmp_path / "overlay.yaml").write_text(yaml.safe_dump(overlay))
    args = ["results/objects/decomposition.parquet", "--cores", "2", "--configfile",
            str(ROOT / "profiles" / "smoke.yaml"), str(tmp_path / "overlay.yaml")]  # fmt: skip

    def decomposed(proc) -> list[str]:
        import re

        return sorted(re.findall(r"Finished jobid: \d+ \(Rule: decompose_mesh\)", proc.stdout + proc.stderr))

    first = run_snakemake(*args, cwd=tmp_path)
    assert len(decomposed(first)) == 3
    objects = tmp_path / "results" / "objects"
    mtimes = {p: p.stat().st_mtime_ns for p in objects.glob("*/model.xml")}
    (tmp_path / "ext" / "block.obj").write_text(_obj(box.apply_scale(1.2)))  # the user edits one mesh
    second = run_snakemake(*args, cwd=tmp_path)
    assert len(decomposed(second)) == 1, second.stderr[-3000:]
    changed = {p.parent.name for p, t in mtimes.items() if p.stat().st_mtime_ns != t}
    assert changed == {"ext_block"}
    cat = OS.load_catalog(objects / "objects.parquet").set_index("object_id")
    assert cat.loc["ext_block", "dim_z"] == pytest.approx(0.096)
    assert "Nothing to be done" in run_snakemake(*args, "-n", cwd=tmp_path).stdout


def test_import_gallery_shows_the_mesh_as_given_beside_the_object_and_the_repair(tmp_path):
    (tmp_path / "mm.stl").write_bytes(trimesh.exchange.stl.export_stl(trimesh.creation.box([60.0, 50.0, 120.0])))
    (tmp_path / "m.csv").write_text("file,class,split\nmm.stl,box,test\n")
    ((row, mesh, _),) = EXT.import_external(tmp_path, tmp_path / "m.csv")
    original = EXT.original_meshes(tmp_path, tmp_path / "m.csv", ["ext_mm"])["ext_mm"]
    assert sorted(original.extents) == pytest.approx([0.05, 0.06, 0.12])  # as given, in the import's units
    from pipeline.objects.gallery import import_gallery

    fig = import_gallery([("ext_mm", original, mesh, row["repair"])], "imported")
    assert len(fig.axes) == 2 and any("millimetres" in t.get_text() for t in fig.texts)
