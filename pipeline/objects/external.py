"""External meshes imported into the object set (thesis Section 5.4 uses its own 294 models; a user can bring theirs).

A folder of OBJ/STL files and a CSV of file, class, split: each mesh is repaired where trimesh can and otherwise
rejected with a recorded reason, never silently wrong (docs/objects.md).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import trimesh

from pipeline.objects.classes import CLASSES
from pipeline.objects.meshes import MeshError, check_mesh, load_mesh, to_object_frame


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


def import_external(folder: str | Path, csv: str | Path, max_extent: float = 0.225):
    """Import user meshes: yields (row, mesh or None, reason or ""). A bad row is a recorded rejection."""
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
            mesh = repair(mesh)
            scale = float(row.get("scale") or 1.0)
            if scale != 1.0:
                mesh.apply_scale(scale)
            mesh = to_object_frame(mesh)
            check_mesh(mesh, max_extent)
            seen.add(oid)
            yield {**row, "object_id": oid}, mesh, ""
        except MeshError as err:
            yield row, None, str(err)
