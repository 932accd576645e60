"""Meshes a reader can trust (docs/robustness.md): every written object mesh is one watertight
body after a default `trimesh.load`, and broken user meshes are repaired (recorded, with the volume change) or
rejected with the reason."""

import re

import numpy as np
import pytest
import trimesh

from pipeline.objects import external as EXT
from pipeline.objects.classes import CLASSES
from pipeline.objects.contacts import boundary_openings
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
    """A wide opening whose rim is not flat (here a rim waving 20 mm up and down) is a missing side, not a lid."""
    c = SPHERE.triangles_center
    wavy = c[:, 2] < 0.02 * np.cos(3 * np.arctan2(c[:, 1], c[:, 0]))
    with pytest.raises(MeshError, match=r"not repairable: a hole \d+ mm wide .* not flat enough to cap"):
        EXT.robust_repair(trimesh.Trimesh(SPHERE.vertices, SPHERE.faces[wavy], process=False), MAX)


def test_flat_opening_is_capped_and_recorded():
    """A sphere cut flat at z = 20 mm (a 69 mm opening, a kettle's open top): closed by its cap, the truncated
    sphere's volume (pi h^2 (3r - h) / 3 off, h = 20 mm) within the rim's facets."""
    mesh, note = _ok(_open(0.02))
    assert re.search(r"capped 1 flat opening\(s\) \(6\d mm\)", note) and "volume" in note
    r, h = 0.04, 0.02
    assert mesh.volume == pytest.approx(SPHERE.volume - np.pi * h**2 * (3 * r - h) / 3, rel=0.03)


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


# ----------------------------------------------------------------------------------------------
# Compound meshes and panelled surfaces (contact tolerance), honest hole widths
# ----------------------------------------------------------------------------------------------
def _side_by_side(gap: float) -> trimesh.Trimesh:
    b2 = BOX.copy()
    b2.apply_translation([0.05 + gap, 0.0, 0.0])
    return trimesh.util.concatenate([BOX, b2])


def test_touching_pieces_are_one_object_pieces_apart_name_the_gap():
    """Two boxes 0.02 mm apart (a convex decomposition's parts) weld into one; 5 mm apart they are two objects,
    and the reason says how far apart against the tolerance (1 % of the 105 mm extent)."""
    mesh, note = _ok(_side_by_side(2e-5))
    assert "welded 2 touching pieces" in note and mesh.volume == pytest.approx(2 * 0.05**3, rel=0.05)
    with pytest.raises(MeshError, match=r"at least 5\.0 mm apart \(> the contact tolerance 1\.\d mm\)"):
        EXT.robust_repair(_side_by_side(0.005), MAX)
    _ok(_side_by_side(0.005), contact_tolerance=0.06)  # the config key decides what touches


def _panelled_sphere(gap: float) -> trimesh.Trimesh:
    """An 80 mm ball of 12 panels (faces grouped by the nearest icosahedron vertex), each with its own vertices
    pulled `gap` / 2 towards its panel's centre: a ball whose panels do not share vertices."""
    ball = trimesh.creation.icosphere(3, 0.04)
    centres = trimesh.creation.icosphere(0, 0.04).vertices
    panel = np.argmin(np.linalg.norm(ball.triangles_center[:, None] - centres[None], axis=2), axis=1)
    pieces = []
    for k, c in enumerate(centres):
        part = trimesh.Trimesh(ball.vertices, ball.faces[panel == k], process=False)
        part.remove_unreferenced_vertices()
        v = part.vertices + gap / 2 * trimesh.unitize(c - part.vertices)
        pieces.append(trimesh.Trimesh(0.04 * trimesh.unitize(v), part.faces, process=False))
    return trimesh.util.concatenate(pieces)


def test_panelled_sphere_seams_are_not_holes():
    balls = _panelled_sphere(4e-4)
    openings = boundary_openings(balls, 0.01 * 0.08)
    assert len(openings) == 12 and all(seam for _, seam in openings)
    mesh, note = _ok(balls)
    assert "12 seams within 0.8 mm closed" in note and mesh.volume == pytest.approx(SPHERE.volume, rel=0.05)


def test_hole_width_is_one_loops_circle():
    """A 20 mm hole drilled through a cup's side: each rim (outside and inside of the wall) is 20 mm across."""
    cup, _ = generate("cup", 0, 1234)
    c = cup.triangles_center
    z = cup.bounds[:, 2].mean()
    r = np.hypot(c[:, 0], c[:, 1])
    drill = np.linalg.norm(c - [r[np.abs(c[:, 2] - z) < 0.01].max(), 0, z], axis=1) < 0.01
    openings = boundary_openings(trimesh.Trimesh(cup.vertices, cup.faces[~drill], process=False), 1e-3)
    assert len(openings) == 2 and not any(seam for _, seam in openings)
    assert [w for w, _ in openings] == pytest.approx([0.02, 0.02], rel=0.1)


def test_the_volume_bound_is_the_config_value(monkeypatch):
    monkeypatch.setattr(EXT, "voxel_remesh", lambda mesh, resolution, close: trimesh.creation.icosphere(3, 0.041))
    _ok(_open(0.0395))  # +8 %: within the default 30 %
    with pytest.raises(MeshError, match=r"\+\d+% \(> objects\.external\.max_volume_change 5%"):
        EXT.robust_repair(_open(0.0395), MAX, max_volume_change=0.05)


def test_a_soup_of_many_pieces_skips_the_pairwise_gaps(monkeypatch):
    """Past `MAX_PIECES` no n^2 gap matrix: every piece is kept for the remesh, which alone decides what touches."""
    pieces = _side_by_side(0.005).split(only_watertight=False)
    with pytest.raises(MeshError, match="apart"):
        EXT.touching(pieces, np.ones(2), 1e-3, "cm^3")
    monkeypatch.setattr(EXT, "MAX_PIECES", 1)
    gaps, keep = EXT.touching(pieces, np.ones(2), 1e-3, "cm^3")
    assert keep.all() and not gaps.any()
