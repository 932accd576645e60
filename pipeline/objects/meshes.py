"""Valid solids of the object set (thesis Section 5.4): the object frame, the checks every mesh passes (generated or
imported), and mesh files (OBJ in metres, written only when their content changes)."""

from __future__ import annotations

import hashlib
import io
from pathlib import Path

import numpy as np
import trimesh

from pipeline.core.atomic import atomic_path, remove_partials


class MeshError(ValueError):
    """A mesh that cannot become a valid object (the message is the recorded rejection reason)."""


def to_object_frame(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """Translate so the lowest point is at z = 0 and the footprint's box is centred on x = y = 0."""
    lo, hi = mesh.bounds
    mesh = mesh.copy()
    mesh.apply_translation([-(lo[0] + hi[0]) / 2, -(lo[1] + hi[1]) / 2, -lo[2]])
    return mesh


def check_mesh(mesh: trimesh.Trimesh, max_extent: float, min_extent: float = 0.01) -> None:
    """Raise MeshError naming the first problem: empty, NaN, open or non-manifold, volume, absurd size."""
    if mesh is None or len(mesh.faces) == 0 or len(mesh.vertices) == 0:
        raise MeshError("empty mesh (no faces)")
    if not np.all(np.isfinite(mesh.vertices)):
        raise MeshError("NaN or infinite vertex coordinates")
    edges = mesh.edges_sorted
    _, counts = np.unique(edges, axis=0, return_counts=True)
    if np.any(counts > 2):
        raise MeshError(f"non-manifold: {int(np.sum(counts > 2))} edges shared by more than two faces")
    if not mesh.is_watertight:
        raise MeshError(f"not watertight: {int(np.sum(counts == 1))} boundary edges (holes trimesh cannot fill)")
    if not mesh.is_winding_consistent:
        raise MeshError("inconsistent face winding")
    vol = float(mesh.volume)
    if not vol > 0:
        raise MeshError(f"non-positive volume {vol:.3g} m^3")
    ext = float(np.max(mesh.extents))
    if ext > max_extent:
        hint = " (millimetres? the mesh must be in metres)" if ext > 10 * max_extent else ""
        raise MeshError(f"too large: largest extent {ext:.4g} m > {max_extent} m{hint}")
    if ext < min_extent:
        raise MeshError(f"too small: largest extent {ext:.4g} m < {min_extent} m")


def as_loaded(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """The mesh as a default `trimesh.load` of its written OBJ sees it (vertices merged by position)."""
    return trimesh.load(io.StringIO(mesh_text(mesh)), file_type="obj")


def check_as_loaded(mesh: trimesh.Trimesh) -> None:
    """Raise MeshError unless the written file, loaded with trimesh's defaults, is one watertight body.

    `check_mesh` sees the vertices as they are; a boolean can leave distinct vertices at identical coordinates
    that a reader merges into edges of four faces (docs/robustness.md), so written meshes pass this too."""
    loaded = as_loaded(mesh)
    if not loaded.is_watertight:
        edges = loaded.edges_sorted
        _, counts = np.unique(edges, axis=0, return_counts=True)
        raise MeshError(
            f"not watertight once loaded (vertices merged by position): {int(np.sum(counts > 2))} edges of more "
            f"than two faces, {int(np.sum(counts == 1))} boundary edges"
        )
    if loaded.body_count != 1:
        raise MeshError(f"{loaded.body_count} disconnected bodies once loaded (vertices merged by position)")


# ----------------------------------------------------------------------------------------------
# Mesh files
# ----------------------------------------------------------------------------------------------
def write_if_changed(text: str, path: str | Path) -> bool:
    """Write `text` atomically unless the file already holds exactly it (keeps its mtime: no needless reruns
    of the per-object jobs downstream when the set grows or one object changes). True when written."""
    path = Path(path)
    if path.exists() and path.read_text() == text:
        remove_partials(path)  # what a killed earlier run left beside an unchanged file
        return False
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return True


def mesh_text(mesh: trimesh.Trimesh) -> str:
    """OBJ text of a mesh (vertices in metres, no normals or materials)."""
    return trimesh.exchange.obj.export_obj(mesh, include_normals=False, include_texture=False, write_texture=False)


def write_mesh(mesh: trimesh.Trimesh, path: str | Path) -> Path:
    """Write an OBJ atomically, leaving an identical existing file untouched."""
    return write_mesh_text(mesh_text(mesh), path)


def write_mesh_text(text: str, path: str | Path) -> Path:
    """Write OBJ text (`mesh_text`) atomically, leaving an identical existing file untouched."""
    write_if_changed(text, path)
    return Path(path)


def text_digest(text: str) -> str:
    """SHA-256 of a mesh's OBJ text: the catalogue's `mesh_sha256`, whose change alone reruns that object's
    decomposition (docs/objects.md)."""
    return hashlib.sha256(text.encode()).hexdigest()


def mesh_from_text(text: str) -> trimesh.Trimesh:
    """An OBJ text as `load_mesh` reads the same file (no automatic processing)."""
    return _one_mesh(trimesh.load(io.StringIO(text), file_type="obj", force="mesh", process=False))


def load_mesh(path: str | Path) -> trimesh.Trimesh:
    """Read an OBJ/STL as one mesh without trimesh's automatic processing (so problems stay visible), geometry
    only: an OBJ's texture coordinates and normals split a vertex at every UV seam, and a merge that respects them
    leaves each seam open (a textured ball's panels read as holes); the object's surface is the positions alone."""
    mesh = _one_mesh(trimesh.load(str(path), force="mesh", process=False))
    return trimesh.Trimesh(mesh.vertices, mesh.faces, process=False)


def _one_mesh(loaded: trimesh.Trimesh | trimesh.Scene) -> trimesh.Trimesh:
    """What `trimesh.load(..., force="mesh")` returned, as one mesh: an empty file gives an empty scene."""
    if isinstance(loaded, trimesh.Scene):
        geoms = list(loaded.geometry.values())
        loaded = trimesh.util.concatenate(geoms) if geoms else trimesh.Trimesh()
    return loaded
