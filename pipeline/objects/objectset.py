"""The object set of thesis Section 5.4: which objects, their train/test split, and the catalogue `objects.parquet`.

The thesis's 294-object, 20-class model set is not public, so the set is generated (pipeline.objects.recipes, from
the geometry of pipeline.objects.primitives) and can be joined by a user's own meshes (pipeline.objects.external).
`plan` fixes ids, splits and seeds from the config alone; `make_objects` builds the meshes and the catalogue.

Conventions (docs/objects.md):
- metres; object frame z up, lowest point at z = 0, x-y centred on the footprint's box; upright (stable) pose;
- utensils (fork, spoon, spatula, knife, scissors) stand along z, handle down, to stand in a cup of water (5.4);
- reference size: the largest extent stays <= `max_extent` (0.225 m), so at the scene scale 1.1 of Section 5.4
  every object fits a 0.25 m cube and the grasp aperture of a human-sized hand.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
import trimesh

from pipeline.core.formats import read_parquet
from pipeline.core.seeds import derive_seed
from pipeline.objects.classes import CLASSES, WEIGHT_RANGES_G, placement_rule
from pipeline.objects.external import REPAIR_KEYS, import_external
from pipeline.objects.meshes import mesh_from_text, mesh_text, text_digest
from pipeline.objects.recipes import generate

CATALOG_SCHEMA = pa.schema(
    [
        ("object_id", pa.string()),
        ("class_name", pa.string()),
        ("class_index", pa.int32()),
        ("split", pa.string()),
        ("source", pa.string()),
        ("variant", pa.string()),
        ("dim_x", pa.float64()),
        ("dim_y", pa.float64()),
        ("dim_z", pa.float64()),
        ("volume", pa.float64()),
        ("weight_min_g", pa.float64()),
        ("weight_max_g", pa.float64()),
        ("placement", pa.string()),
        ("mesh_path", pa.string()),
        ("mesh_sha256", pa.string()),  # of the OBJ text in meshes.parquet (a change reruns that decomposition)
        ("model_path", pa.string()),
        ("n_vertices", pa.int32()),
        ("n_faces", pa.int32()),
        ("seed", pa.int64()),
        ("repair", pa.string()),  # external meshes: what robust_repair changed, volume before/after ("" if nothing)
    ]
)

#: `meshes.parquet`: every object's OBJ text, the one declared file that carries the meshes from `make_objects` (a
#: checkpoint, which cannot declare per-object files) to `decompose_mesh[object_id]`, which writes `mesh.obj`.
MESHES_SCHEMA = pa.schema(
    [("object_id", pa.string()), ("class_name", pa.string()), ("mesh_sha256", pa.string()), ("obj", pa.large_string())]
)

REJECTED_SCHEMA = pa.schema(
    [("file", pa.string()), ("class_name", pa.string()), ("split", pa.string()), ("reason", pa.string())]
)


# ----------------------------------------------------------------------------------------------
# The object set: counts, splits, catalogue
# ----------------------------------------------------------------------------------------------
def test_counts(counts: Mapping[str, int], test_fraction: float) -> dict[str, int]:
    """Test objects per class: largest-remainder apportionment of round(N * fraction) over classes of >= 2 objects.

    Each such class gets at least one test object and keeps at least one for training, so every class is in
    training (Section 5.4: 250 train over 20 classes, 44 test over 19 classes for the thesis's 294; the dustpan's
    single object trains).
    """
    eligible = [c for c in CLASSES if counts.get(c, 0) >= 2]
    total = int(round(sum(counts.values()) * test_fraction))
    if not eligible or total == 0:
        return {c: 0 for c in counts}
    total = min(max(total, len(eligible)), sum(counts[c] - 1 for c in eligible))
    ideal = {c: counts[c] * total / sum(counts[c] for c in eligible) for c in eligible}
    out = {c: min(max(1, int(math.floor(ideal[c]))), counts[c] - 1) for c in eligible}
    order = sorted(eligible, key=lambda c: (-(ideal[c] - math.floor(ideal[c])), CLASSES.index(c)))
    k = 0
    while sum(out.values()) < total and k < 10 * len(order):
        c = order[k % len(order)]
        if out[c] < counts[c] - 1:
            out[c] += 1
        k += 1
    while sum(out.values()) > total:  # floors at 1 may overshoot: take back from the largest
        c = max((c for c in out if out[c] > 1), key=lambda c: (out[c] - ideal[c], out[c]))
        out[c] -= 1
    return {c: out.get(c, 0) for c in counts}


@dataclass
class ObjectSpec:
    object_id: str
    class_name: str
    index: int
    split: str
    seed: int


def plan(counts: Mapping[str, int], test_fraction: float, global_seed: int) -> list[ObjectSpec]:
    """Ids, splits and seeds of the procedural set, from the config alone (no geometry).

    Object i of a class has id `{class}_{i:02d}` and seed derive_seed(global, "make_objects", id), so an object does
    not change when other classes' counts change. Which objects are tested is a seeded draw per class.
    """
    unknown = sorted(set(counts) - set(CLASSES))
    if unknown:
        raise ValueError(f"unknown object classes {unknown}; known: {CLASSES}")
    n_test = test_counts(counts, test_fraction)
    specs = []
    for c in CLASSES:
        n = int(counts.get(c, 0))
        rng = np.random.default_rng(derive_seed(global_seed, "make_objects", "split", c))
        test = set(rng.permutation(n)[: n_test.get(c, 0)].tolist())
        for i in range(n):
            oid = f"{c}_{i:02d}"
            specs.append(ObjectSpec(oid, c, i, "test" if i in test else "train",
                                    derive_seed(global_seed, "make_objects", oid)))  # fmt: skip
    return specs


def catalog_row(spec_id: str, class_name: str, split: str, source: str, variant: str, mesh: trimesh.Trimesh,
                results: str, seed: int, repair: str = "") -> dict[str, Any]:  # fmt: skip
    lo_g, hi_g = WEIGHT_RANGES_G[class_name]
    ext = mesh.extents
    return {
        "object_id": spec_id, "class_name": class_name, "class_index": CLASSES.index(class_name), "split": split,
        "source": source, "variant": variant, "dim_x": float(ext[0]), "dim_y": float(ext[1]),
        "dim_z": float(ext[2]), "volume": float(mesh.volume), "weight_min_g": float(lo_g),
        "weight_max_g": float(hi_g), "placement": placement_rule(class_name),
        "mesh_path": f"{results}/{spec_id}/mesh.obj", "mesh_sha256": "", "model_path": f"{results}/{spec_id}/model.xml",
        "n_vertices": len(mesh.vertices), "n_faces": len(mesh.faces), "seed": int(seed), "repair": repair,
    }  # fmt: skip


# ----------------------------------------------------------------------------------------------
# The stage
# ----------------------------------------------------------------------------------------------
@dataclass
class ObjectSet:
    catalog: pd.DataFrame
    rejected: pd.DataFrame
    meshes: dict[str, trimesh.Trimesh] = field(repr=False, default_factory=dict)
    texts: dict[str, str] = field(repr=False, default_factory=dict)  # object_id -> OBJ text (`mesh_text`)


def make_objects(counts: Mapping[str, int], test_fraction: float, global_seed: int, max_extent: float = 0.225,
                 results: str = "results/objects", external: Mapping[str, str] | None = None,
                 log=None) -> ObjectSet:  # fmt: skip
    """Generate the procedural set (and import external meshes): the catalogue and the meshes, in memory."""
    rows, meshes, rejected = [], {}, []
    specs = plan(counts, test_fraction, global_seed)
    for k, spec in enumerate(specs):
        mesh, variant = generate(spec.class_name, spec.index, spec.seed, max_extent)
        rows.append(catalog_row(spec.object_id, spec.class_name, spec.split, "procedural", variant, mesh, results,
                                spec.seed))  # fmt: skip
        meshes[spec.object_id] = mesh
        if log is not None and (k + 1) % 20 == 0:
            log.info("generated %d/%d objects", k + 1, len(specs))
    if external and external.get("csv"):
        for row, mesh, reason in import_external(
            external["folder"], external["csv"], max_extent, **{k: external[k] for k in REPAIR_KEYS if k in external}
        ):
            if mesh is None:
                rejected.append({"file": str(row.get("file", "")), "class_name": str(row.get("class", "")),
                                 "split": str(row.get("split", "")), "reason": reason})  # fmt: skip
                if log is not None:
                    log.warning("rejected external mesh %s: %s", row.get("file"), reason)
                continue
            oid = row["object_id"]
            rows.append(catalog_row(oid, row["class"].strip(), row["split"].strip(), "external", str(row["file"]),
                                    mesh, results, 0, row.get("repair", "")))  # fmt: skip
            if log is not None and row.get("repair"):
                log.info("repaired external mesh %s: %s", row.get("file"), row["repair"])
            meshes[oid] = mesh
    catalog = pd.DataFrame(rows, columns=CATALOG_SCHEMA.names)
    texts = {oid: mesh_text(m) for oid, m in meshes.items()}
    catalog["mesh_sha256"] = [text_digest(texts[oid]) for oid in catalog["object_id"]]
    return ObjectSet(catalog, pd.DataFrame(rejected, columns=REJECTED_SCHEMA.names), meshes, texts)


def mesh_bundle(objects: ObjectSet) -> pd.DataFrame:
    """The `meshes.parquet` rows (schema `MESHES_SCHEMA`), in catalogue order."""
    cat = objects.catalog
    return pd.DataFrame({"object_id": cat["object_id"], "class_name": cat["class_name"],
                         "mesh_sha256": cat["mesh_sha256"], "obj": [objects.texts[o] for o in cat["object_id"]]})  # fmt: skip


def load_bundle(path: str | Path, object_ids: list[str] | None = None) -> pd.DataFrame:
    """Rows of `meshes.parquet` (all, or those of `object_ids`, each required), each text checked against its
    digest so a mesh that differs from the catalogue's is an error, never a silently different object."""
    df = read_parquet(path)
    if object_ids is not None:
        missing = sorted(set(object_ids) - set(df["object_id"]))
        if missing:
            raise ValueError(f"{path}: no mesh for {missing}")
        df = df.set_index("object_id").loc[list(object_ids)].reset_index()
    for oid, text, digest in zip(df["object_id"], df["obj"], df["mesh_sha256"], strict=True):
        if text_digest(text) != digest:
            raise ValueError(f"{path}: the mesh of {oid} does not match its digest")
    return df


def bundle_meshes(path: str | Path, object_ids: list[str] | None = None) -> dict[str, trimesh.Trimesh]:
    """object_id -> mesh, read from `meshes.parquet` as `load_mesh` reads the written `mesh.obj`."""
    df = load_bundle(path, object_ids)
    return {oid: mesh_from_text(t) for oid, t in zip(df["object_id"], df["obj"], strict=True)}


def load_catalog(path: str | Path) -> pd.DataFrame:
    """Read `objects.parquet` (schema `CATALOG_SCHEMA`, docs/objects.md); checks the columns are there."""
    df = read_parquet(path)
    missing = [c for c in CATALOG_SCHEMA.names if c not in df.columns]
    if missing:
        raise ValueError(f"{path}: not an object catalogue, missing columns {missing}")
    return df
