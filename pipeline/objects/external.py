"""External meshes imported into the object set (thesis Section 5.4 uses its own 294 models; a user can bring theirs).

A folder of OBJ/STL files and a CSV of file, class, split: each mesh is repaired where trimesh can and otherwise
rejected with a recorded reason, never silently wrong (docs/objects.md).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import trimesh

from pipeline.core.config import schema_default
from pipeline.objects.classes import CLASSES
from pipeline.objects.contacts import boundary_openings, cap_openings, contact_groups, piece_gaps, weld_gap
from pipeline.objects.meshes import MeshError, check_as_loaded, check_mesh, load_mesh, to_object_frame


def repair(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """What trimesh can repair: merge duplicate vertices, drop degenerate/duplicate faces, fix winding and
    normals, fill small (triangle/quad) holes. NaN vertices are not repairable (checked first)."""
    if len(mesh.vertices) and not np.all(np.isfinite(mesh.vertices)):
        raise MeshError("NaN or infinite vertex coordinates")
    if len(mesh.faces) == 0:
        raise MeshError("empty mesh (no faces)")
    mesh = mesh.copy()
    mesh.merge_vertices()
    mesh.update_faces(mesh.nondegenerate_faces())
    mesh.update_faces(mesh.unique_faces())
    mesh.remove_unreferenced_vertices()
    if len(mesh.faces) == 0:
        raise MeshError("empty mesh (only degenerate faces)")
    trimesh.repair.fix_winding(mesh)
    trimesh.repair.fix_inversion(mesh)
    if not mesh.is_watertight:
        trimesh.repair.fill_holes(mesh)
        trimesh.repair.fix_normals(mesh)
    return mesh


# ----------------------------------------------------------------------------------------------
# Robust repair: units, a voxel remesh through manifold3d, one body
# ----------------------------------------------------------------------------------------------
REMESH_RESOLUTION = 128  # voxels along the largest extent: 0.8-1.8 mm for 0.1-0.225 m objects
MAX_VOLUME_CHANGE = schema_default("objects.external.max_volume_change")  # a remesh beyond it reshaped, not repaired
CONTACT_TOLERANCE = schema_default("objects.external.contact_tolerance")  # 1 mm on a 100 mm object
REPAIR_KEYS = ("contact_tolerance", "max_volume_change")  # the objects.external keys `import_external` takes
MAX_HOLE_FRACTION = 0.25  # a hole wider than this share of the largest extent is a missing side, not a hole
MAX_PIECES = 256  # beyond this many pieces, no pairwise gaps: all are welded by the remesh, which keeps apart what is
DEBRIS_FRACTION = 0.02  # pieces under this share of the volume are scan debris, dropped


def _is_valid(mesh: trimesh.Trimesh, max_extent: float) -> str:
    """'' when the mesh passes `check_mesh` and is one body, else the reason."""
    try:
        check_mesh(mesh, max_extent, min_extent=0.0)
    except MeshError as err:
        return str(err)
    return "" if mesh.body_count == 1 else f"{mesh.body_count} disconnected bodies"


def guess_units(mesh: trimesh.Trimesh, max_extent: float, min_extent: float = 0.01) -> float:
    """The factor to metres for a mesh far too large to be metres (> 10 x `max_extent`): millimetres, else
    centimetres, whichever brings the largest extent inside [min_extent, max_extent]; 1.0 when none does."""
    ext = float(np.max(mesh.extents))
    if ext <= 10 * max_extent:
        return 1.0
    for factor in (0.001, 0.01):
        if min_extent <= ext * factor <= max_extent:
            return factor
    return 1.0


def surface_voxels(mesh: trimesh.Trimesh, origin: np.ndarray, pitch: float) -> np.ndarray:
    """Boolean grid of the voxels the surface passes through: every triangle sampled on a barycentric grid at
    half a voxel (vectorised per subdivision count; trimesh's `voxelized` subdivides the mesh, far slower on big
    flat triangles)."""
    tri = mesh.triangles
    longest = np.linalg.norm(tri[:, [1, 2, 0]] - tri, axis=2).max(axis=1)
    steps = np.maximum(1, np.ceil(longest / (0.5 * pitch)).astype(int))
    points = [tri.reshape(-1, 3)]
    for n in np.unique(steps):
        i, j = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij")
        keep = i + j <= n
        u, v = i[keep] / n, j[keep] / n
        t = tri[steps == n]
        a, b, c = t[:, 0, None], t[:, 1, None], t[:, 2, None]
        points.append((a + u[None, :, None] * (b - a) + v[None, :, None] * (c - a)).reshape(-1, 3))
    idx = np.floor((np.concatenate(points) - origin) / pitch).astype(np.int64)
    grid = np.zeros(idx.max(axis=0) + 2, bool)
    grid[idx[:, 0], idx[:, 1], idx[:, 2]] = True
    return grid


def voxel_remesh(mesh: trimesh.Trimesh, resolution: int = REMESH_RESOLUTION, close: int = 1) -> trimesh.Trimesh:
    """A watertight remesh of any triangle soup: voxelise the surface, close gaps of up to 2 x `close` voxels
    (dilate, fill the inside, erode), smooth, marching cubes, then through manifold3d (which guarantees a
    manifold result) with a simplification back to about the input's detail."""
    import manifold3d
    from scipy import ndimage
    from skimage.measure import marching_cubes

    pitch = float(np.max(mesh.extents)) / resolution
    origin = mesh.bounds[0] - pitch  # voxel i covers origin + [i, i + 1) * pitch
    pad = close + 3
    grid = np.pad(surface_voxels(mesh, origin, pitch), pad)
    solid = ndimage.binary_fill_holes(ndimage.binary_dilation(grid, iterations=close)) if close else grid
    if close:
        solid = ndimage.binary_erosion(solid, iterations=close, border_value=0) | grid
    solid = ndimage.binary_fill_holes(solid)
    # the surface runs through the shell voxels' centres, not their outer faces (else +half a voxel all round)
    weight = solid.astype(np.float32)
    weight[grid & ~ndimage.binary_erosion(solid)] = 0.5
    level = ndimage.gaussian_filter(weight, 0.7)
    verts, faces, _, _ = marching_cubes(level, 0.5)
    verts = origin + (verts - pad + 0.5) * pitch  # index space (voxel centres) -> metres
    faces = faces[:, ::-1]  # skimage's winding points inwards for a solid above the level
    man = manifold3d.Manifold(
        manifold3d.Mesh(
            vert_properties=np.ascontiguousarray(verts, dtype=np.float32),
            tri_verts=np.ascontiguousarray(faces, dtype=np.uint32),
        )
    )
    if man.status() != manifold3d.Error.NoError:
        raise MeshError(f"voxel remesh did not give a manifold ({man.status().name})")
    man = man.simplify(pitch * 0.3)
    out = man.to_mesh()
    result = trimesh.Trimesh(np.asarray(out.vert_properties)[:, :3], np.asarray(out.tri_verts), process=True)
    if result.volume < 0:
        result.invert()
    return result


def touching(pieces: list[trimesh.Trimesh], sizes: np.ndarray, tolerance: float, unit: str):
    """(gaps between the pieces, which pieces form the object): the contact group (`contact_groups`) of the
    largest total size; MeshError naming the gap when another group of at least `DEBRIS_FRACTION` of the size
    stands apart beyond `tolerance` (smaller groups are debris)."""
    if len(pieces) > MAX_PIECES:  # a soup of loose triangles: the pairwise gaps would cost n^2; the remesh decides
        return np.zeros((len(pieces), len(pieces))), np.ones(len(pieces), bool)
    gaps = piece_gaps(pieces, max(tolerance, 1e-4) / 2)
    label = contact_groups(gaps, tolerance)
    group = np.bincount(label, sizes)
    main = int(np.argmax(group))
    apart = [g for g in range(len(group)) if g != main and group[g] >= DEBRIS_FRACTION * sizes.sum()]
    if apart:
        gap = min(float(gaps[np.ix_(label == main, label == g)].min()) for g in apart)
        scale = 1e6 if unit == "cm^3" else 1e4
        raise MeshError(
            f"{len(apart) + 1} separate bodies of comparable size "
            f"({', '.join(f'{group[g] * scale:.1f}' for g in [main, *apart])} {unit}) at least {gap * 1000:.1f} mm "
            f"apart (> the contact tolerance {tolerance * 1000:.1f} mm): not one object; give one object per file, or "
            "raise objects.external.contact_tolerance if they are meant to touch"
        )
    return gaps, label == main


def one_body(mesh: trimesh.Trimesh, tolerance: float = 0.0) -> tuple[trimesh.Trimesh, list[str], float]:
    """The pieces as one object: overlapping pieces joined (exact union); pieces within `tolerance` of each other
    (a convex decomposition's touching parts) kept together for a weld, returned with the widest gap the weld must
    bridge (`weld_gap`; 0 when one body already); debris under `DEBRIS_FRACTION` of the volume apart from the rest
    dropped. MeshError, naming the gap, when pieces of comparable size stand apart beyond `tolerance`."""
    notes: list[str] = []
    if mesh.body_count == 1:
        return mesh, notes, 0.0
    pieces = mesh.split(only_watertight=False)
    if all(p.is_volume for p in pieces):
        joined = trimesh.boolean.union(pieces, engine="manifold")
        if joined.body_count < len(pieces):
            notes.append(f"joined {len(pieces)} overlapping pieces into {joined.body_count}")
        mesh = joined
        if mesh.body_count == 1:
            return mesh, notes, 0.0
        pieces = mesh.split(only_watertight=False)
    vols = np.array([abs(p.volume) for p in pieces])
    gaps, keep = touching(pieces, vols, tolerance, "cm^3")
    dropped = ~keep
    if dropped.any():
        notes.append(
            f"dropped {int(dropped.sum())} debris piece(s) ({vols[dropped].sum() / vols.sum():.1%} of the volume)"
        )
    keep = np.flatnonzero(~dropped)
    if len(keep) == 1:
        return pieces[int(keep[0])], notes, 0.0
    return trimesh.util.concatenate([pieces[k] for k in keep]), notes, weld_gap(gaps[np.ix_(keep, keep)])


def _remesh_until_it_loads(mesh: trimesh.Trimesh, close: int, problem: str) -> trimesh.Trimesh:
    """`voxel_remesh` at `REMESH_RESOLUTION`, and on two slightly different grids when the result would not load
    as one watertight body (a simplification can leave two vertices at one position)."""
    last = ""
    for resolution in (REMESH_RESOLUTION, REMESH_RESOLUTION + 5, REMESH_RESOLUTION + 11):
        try:
            out = voxel_remesh(mesh, resolution, close)
            if out.body_count > 1 and out.is_watertight:
                return out  # pieces apart: `one_body` judges them (welds, drops debris or names the gap)
            check_as_loaded(out)
            return out
        except MeshError as err:
            last = str(err)
    raise MeshError(f"{problem}; remesh failed: {last}")


def _trimesh_repairs(before: trimesh.Trimesh, after: trimesh.Trimesh) -> list[str]:
    """What `repair` changed, in words (the input with its vertices merged, as a default load sees it)."""
    notes = []
    cleaned = before.copy()
    cleaned.update_faces(cleaned.nondegenerate_faces())
    cleaned.update_faces(cleaned.unique_faces())
    dropped, added = len(before.faces) - len(cleaned.faces), len(after.faces) - len(cleaned.faces)
    if dropped > 0:
        notes.append(f"dropped {dropped} duplicate or degenerate faces")
    if added > 0:
        notes.append(f"filled small holes ({added} faces)")
    if before.is_watertight and (not before.is_winding_consistent or before.volume < 0):
        notes.append("fixed face winding / inside-out orientation")
    return notes


def robust_repair(mesh: trimesh.Trimesh, max_extent: float, scale: float | None = None,
                  contact_tolerance: float = CONTACT_TOLERANCE,
                  max_volume_change: float = MAX_VOLUME_CHANGE) -> tuple[trimesh.Trimesh, str]:  # fmt: skip
    """Make a user mesh a valid object or raise MeshError with the reason; returns (mesh, what was repaired).

    Steps (docs/robustness.md): trimesh's own repairs (`repair`); units (`guess_units`, unless the CSV gives a
    scale); when still open, non-manifold or inconsistently wound (a polygon soup, panels), a solid voxel remesh
    (`voxel_remesh`) that closes holes up to `MAX_HOLE_FRACTION` of the object and seams within the contact
    tolerance (`contact_tolerance` x the largest extent); one body (`one_body`): pieces within the tolerance welded
    by the same remesh. A remesh that changes the volume by more than `max_volume_change` is a rejection. The note
    gives every change, the voxel size and the volume before and after (before: the signed volume of the input
    after trimesh's repairs, approximate for an open scan)."""
    before = mesh.copy()
    before.merge_vertices()
    mesh = repair(mesh)
    notes = _trimesh_repairs(before, mesh)
    factor = guess_units(mesh, max_extent) if scale is None else scale
    if factor != 1.0:
        mesh.apply_scale(factor)
        if scale is None:
            notes.append(f"scaled x{factor:g} ({'millimetres' if factor == 0.001 else 'centimetres'} to metres)")
    vol_before = abs(float(mesh.volume))
    ext = float(np.max(mesh.extents))
    tol, pitch = contact_tolerance * ext, ext / REMESH_RESOLUTION

    def remeshed(source: trimesh.Trimesh, gap: float, problem: str, reference: float) -> trimesh.Trimesh:
        out = _remesh_until_it_loads(source, int(np.ceil(gap / (2 * pitch))) + 1 if gap else 0, problem)
        change = float(out.volume) / reference - 1 if reference > 0 else 0.0
        if abs(change) > max_volume_change:
            raise MeshError(
                f"{problem}; the remesh changed the volume by {change:+.0%} (> objects.external.max_volume_change "
                f"{max_volume_change:.0%}; thin walls or wide holes): not a faithful repair"
            )
        return out

    problem = _is_valid(mesh, max_extent)
    if problem and "too large" not in problem and "bodies" not in problem and mesh.body_count > 1:
        # pieces apart are two objects whatever a remesh would make of them (sized by area: open pieces)
        pieces = mesh.split(only_watertight=False)
        touching(pieces, np.array([p.area for p in pieces]), tol, "cm^2")
    if problem and "too large" not in problem and "bodies" not in problem:
        openings = boundary_openings(mesh, tol)
        hole = max((w for w, seam in openings if not seam), default=0.0)
        if hole > MAX_HOLE_FRACTION * ext:  # a wide opening: closed by its cap where its rim is flat
            capped, widths = cap_openings(mesh, tol)
            openings = boundary_openings(capped, tol)
            hole = max((w for w, seam in openings if not seam), default=0.0)
            if hole > MAX_HOLE_FRACTION * ext:
                raise MeshError(
                    f"{problem}; not repairable: a hole {hole * 1000:.0f} mm wide (one boundary loop's best-fit "
                    f"circle; > {MAX_HOLE_FRACTION:.0%} of the object's {ext * 1000:.0f} mm) whose rim is not flat "
                    "enough to cap: close that side in the mesh"
                )
            mesh = capped
            notes.append(f"capped {len(widths)} flat opening(s) ({', '.join(f'{w * 1000:.0f}' for w in widths)} mm)")
            problem = _is_valid(mesh, max_extent)
    if problem and "too large" not in problem and "bodies" not in problem:
        seams = sum(seam for _, seam in openings)
        gap = max(hole, tol if seams else 0.0)
        mesh = remeshed(mesh, gap, problem, abs(float(mesh.volume)) if notes and "capped" in notes[-1] else vol_before)
        what = f"holes up to {hole * 1000:.0f} mm" + (f", {seams} seams within {tol * 1000:.1f} mm" if seams else "")
        notes.append(f"remeshed ({problem}; {pitch * 1000:.1f} mm voxels, {what} closed)")
    if mesh.body_count != 1:
        mesh, more, gap = one_body(mesh, tol)
        notes += more
        if mesh.body_count != 1:
            n = mesh.body_count
            mesh = remeshed(mesh, gap, f"{n} touching pieces", float(mesh.volume))
            notes.append(
                f"welded {n} touching pieces (gaps up to {gap * 1000:.2f} mm, within the contact tolerance "
                f"{tol * 1000:.1f} mm) by a solid remesh ({pitch * 1000:.1f} mm voxels)"
            )
    try:
        check_as_loaded(mesh)
    except MeshError as err:  # a union or cap whose file would load with edges of four faces
        mesh = remeshed(mesh, 0.0, str(err), float(mesh.volume))
        notes.append(f"remeshed ({err}; {pitch * 1000:.1f} mm voxels)")
    if notes:
        vol_after = float(mesh.volume)
        change = (vol_after - vol_before) / vol_before if vol_before > 0 else float("nan")
        notes.append(f"volume {vol_before * 1e6:.1f} -> {vol_after * 1e6:.1f} cm^3 ({change:+.1%})")
    return mesh, "; ".join(notes)


def read_external_csv(csv: str | Path) -> pd.DataFrame:
    """The external mesh table: columns file, class, split (optional: scale, a unit factor applied on import)."""
    table = pd.read_csv(csv, dtype=str).fillna("")
    missing = {"file", "class", "split"} - set(table.columns)
    if missing:
        raise ValueError(f"{csv}: missing columns {sorted(missing)} (need file, class, split)")
    return table


def external_id(file: str) -> str:
    stem = Path(file).stem.lower()
    return "ext_" + "".join(ch if ch.isalnum() else "_" for ch in stem)


def import_external(folder: str | Path, csv: str | Path, max_extent: float = 0.225,
                    contact_tolerance: float = CONTACT_TOLERANCE, max_volume_change: float = MAX_VOLUME_CHANGE):  # fmt: skip
    """Import user meshes: yields (row, mesh or None, reason or ""). A bad row is a recorded rejection; a
    repaired mesh's row carries `repair` (what changed, with the volume before and after, `robust_repair`)."""
    table = read_external_csv(csv)
    seen: set[str] = set()
    for row in table.to_dict("records"):
        file, cls, split = row["file"], row["class"].strip(), row["split"].strip()
        try:
            if cls not in CLASSES:
                raise MeshError(f"unknown class {cls!r} (known: {', '.join(CLASSES)})")
            if split not in ("train", "test"):
                raise MeshError(f"split must be train or test, not {split!r}")
            oid = external_id(file)
            if oid in seen:
                raise MeshError(f"duplicate object id {oid}")
            path = Path(folder) / file
            if not path.exists():
                raise MeshError(f"file not found: {path}")
            if path.stat().st_size == 0:
                raise MeshError("empty file")
            try:
                mesh = load_mesh(path)
            except Exception as err:  # trimesh raises many kinds on garbage input
                raise MeshError(f"unreadable: {type(err).__name__}: {err}") from None
            scale = float(row["scale"]) if str(row.get("scale") or "").strip() else None
            mesh, note = robust_repair(mesh, max_extent, scale, contact_tolerance, max_volume_change)
            mesh = to_object_frame(mesh)
            check_mesh(mesh, max_extent)
            check_as_loaded(mesh)
            seen.add(oid)
            yield {**row, "object_id": oid, "repair": note}, mesh, ""
        except MeshError as err:
            yield row, None, str(err)


def original_meshes(folder: str | Path, csv: str | Path, object_ids: list[str], max_extent: float = 0.225):
    """The imported files as the user gave them, for the gallery: object_id -> mesh with the import's scale (the
    CSV's, else `guess_units`) and in the object frame, unrepaired; ids whose file no longer loads are left out."""
    out = {}
    for row in read_external_csv(csv).to_dict("records"):
        oid = external_id(row["file"])
        if oid not in object_ids:
            continue
        try:
            mesh = load_mesh(Path(folder) / row["file"])
        except Exception:  # noqa: BLE001 (a picture, not a check: the import recorded what happened)
            continue
        scale = str(row.get("scale") or "").strip()
        mesh.apply_scale(float(scale) if scale else guess_units(mesh, max_extent))
        out[oid] = to_object_frame(mesh)
    return out
