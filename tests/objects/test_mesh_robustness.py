"""Meshes a reader can trust (docs/robustness.md): every written object mesh is one watertight
body after a default `trimesh.load`, and broken user meshes are repaired (recorded, with the volume change) or
rejected with the reason."""

import numpy as np
import pytest
import trimesh

from pipeline.objects import external as EXT
from pipeline.objects.classes import CLASSES
from pipeline.objects.meshes import MeshError, check_as_loaded, to_object_frame, write_mesh
from pipeline.objects.primitives import SECTIONS, lip_ring, vessel
from pipeline.objects.recipes import generate


@pytest.mark.parametrize("class_name", CLASSES)
def test_every_class_writes_one_watertight_body(class_name, tmp_path):
    """Index 1 is a cup 'tumbler' / funnel 'wide': the variants whose lip used to weld into 4-face edges."""
    mesh, _ = generate(class_name, 1, 1234)
    path = write_mesh(mesh, tmp_path / "mesh.obj")
    loaded = trimesh.load(path)  # trimesh's defaults: vertices merged by position
    assert loaded.is_watertight and loaded.body_count == 1 and loaded.volume > 0


def test_lip_on_the_wall_meridians_is_what_broke_the_cups():
    """Known answer: the unturned torus puts vertices on the wall's own edges; the turned one does not."""
    z = np.linspace(0, 0.1, 8)
    outer, cavity = vessel(z, np.full(8, 0.04), 0.0025, 0.004)
    bad = trimesh.creation.torus(0.04 - 0.00125, 0.00225, major_sections=SECTIONS, minor_sections=8)
    bad.apply_translation([0, 0, 0.1 - 0.0025])
    from pipeline.objects.primitives import difference, union

    with pytest.raises(MeshError, match="once loaded"):
        check_as_loaded(difference(union(outer, bad), cavity))
    check_as_loaded(difference(union(outer, lip_ring(0.04 - 0.00125, 0.00225, 0.1 - 0.0025, SECTIONS)), cavity))


# ----------------------------------------------------------------------------------------------
# User meshes: repaired and recorded, or rejected with the reason
# ----------------------------------------------------------------------------------------------
SPHERE = trimesh.creation.icosphere(4, 0.04)
BOX = trimesh.creation.box([0.05, 0.05, 0.05])
MAX = 0.225


def _open(z_cut: float) -> trimesh.Trimesh:
    keep = SPHERE.triangles_center[:, 2] < z_cut
    return trimesh.Trimesh(SPHERE.vertices, SPHERE.faces[keep], process=False)


def _ok(mesh, **kw):
    out, note = EXT.robust_repair(mesh, MAX, **kw)
    out = to_object_frame(out)
    check_as_loaded(out)
    return out, note


def test_open_scan_with_a_small_hole_is_remeshed_and_recorded():
    mesh, note = _ok(_open(0.0395))  # a 14 mm hole in an 80 mm ball: what a scanner leaves under the turntable
    assert "remeshed" in note and "volume" in note
    assert mesh.volume == pytest.approx(SPHERE.volume, rel=0.03)


def test_missing_side_is_rejected_with_the_reason():
    with pytest.raises(MeshError, match=r"not repairable: a hole \d+ mm wide"):
        EXT.robust_repair(_open(0.02), MAX)


def test_inverted_and_duplicated_faces_are_fixed():
    f = SPHERE.faces.copy()
    f[::3] = f[::3, ::-1]
    mesh, note = _ok(trimesh.Trimesh(SPHERE.vertices, f, process=False))
    assert "winding" in note and mesh.volume == pytest.approx(SPHERE.volume, rel=1e-6)
    inside_out = trimesh.Trimesh(SPHERE.vertices, SPHERE.faces[:, ::-1], process=False)
    mesh, note = _ok(inside_out)
    assert mesh.volume == pytest.approx(SPHERE.volume, rel=1e-6) and "inside-out" in note
    dup = trimesh.Trimesh(SPHERE.vertices, np.vstack([SPHERE.faces, SPHERE.faces[:50]]), process=False)
    mesh, note = _ok(dup)
    assert "dropped 50 duplicate" in note and len(mesh.faces) == len(SPHERE.faces)


def test_pieces_overlapping_are_joined_debris_dropped_two_objects_rejected():
    b2 = BOX.copy()
    b2.apply_translation([0.02, 0.0, 0.03])
    mesh, note = _ok(trimesh.util.concatenate([BOX, b2]))
    assert "joined 2" in note and mesh.volume == pytest.approx(2 * 0.05**3 - 0.03 * 0.05 * 0.02)
    crumb = trimesh.creation.box([0.003] * 3)
    crumb.apply_translation([0.1, 0, 0])
    mesh, note = _ok(trimesh.util.concatenate([BOX, crumb]))
    assert "dropped 1 debris" in note and mesh.volume == pytest.approx(0.05**3)
    far = BOX.copy()
    far.apply_translation([0.1, 0, 0])
    with pytest.raises(MeshError, match="2 separate bodies"):
        EXT.robust_repair(trimesh.util.concatenate([BOX, far]), MAX)


def test_millimetres_and_centimetres_are_scaled_and_recorded():
    mesh, note = _ok(trimesh.creation.box([60.0, 50.0, 120.0]))
    assert "millimetres" in note and np.allclose(sorted(mesh.extents), [0.05, 0.06, 0.12])
    mesh, note = _ok(trimesh.creation.box([6.0, 5.0, 8.0]))  # 8 units: too small as mm, centimetres then
    assert "centimetres" in note and np.allclose(sorted(mesh.extents), [0.05, 0.06, 0.08])
    mesh, note = _ok(trimesh.creation.box([60.0, 50.0, 120.0]), scale=0.001)  # the CSV's scale wins, no guess
    assert note == "" and np.allclose(sorted(mesh.extents), [0.05, 0.06, 0.12])


def test_non_manifold_fin_is_remeshed():
    fin = trimesh.Trimesh(BOX.vertices, np.vstack([BOX.faces, [[0, 1, 2]]]), process=False)
    mesh, note = _ok(fin)
    assert "remeshed (non-manifold" in note and mesh.volume == pytest.approx(0.05**3, rel=0.05)


def test_import_records_the_repair(tmp_path):
    folder = tmp_path / "m"
    folder.mkdir()
    (folder / "scan.obj").write_text(trimesh.exchange.obj.export_obj(_open(0.0395)))
    (folder / "mm.stl").write_bytes(trimesh.exchange.stl.export_stl(trimesh.creation.box([60.0, 50.0, 120.0])))
    csv = tmp_path / "m.csv"
    csv.write_text("file,class,split\nscan.obj,ball,train\nmm.stl,box,test\n")
    from pipeline.objects import objectset as OS

    objs = OS.make_objects({"box": 1}, 0.0, 1, external={"folder": str(folder), "csv": str(csv)})
    cat = objs.catalog.set_index("object_id")
    assert "remeshed" in cat.loc["ext_scan", "repair"] and "millimetres" in cat.loc["ext_mm", "repair"]
    assert (cat.loc[cat.source == "procedural", "repair"] == "").all() and objs.rejected.empty


def test_a_remesh_that_reshapes_is_rejected(monkeypatch):
    """A remesh is a repair only while it keeps the volume (within `MAX_VOLUME_CHANGE`); else the reason says so."""
    monkeypatch.setattr(EXT, "voxel_remesh", lambda mesh, resolution, close: trimesh.creation.icosphere(3, 0.05))
    with pytest.raises(MeshError, match=r"the remesh changed the volume by \+\d+%"):
        EXT.robust_repair(_open(0.0395), MAX)
