"""What a scene is built from, for every stage that builds one: the object catalogue (the objects stage's, or the
primitive stand-ins that let the simulation run without it), each object's MuJoCo model file, the physics settings."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import pandas as pd

from pipeline.core.atomic import atomic_path
from pipeline.core.formats import read_parquet
from pipeline.objects.classes import WEIGHT_RANGES_G
from pipeline.objects.objectset import load_catalog as objects_catalog
from pipeline.sim import scenes as S


def physics_kwargs(sim: Mapping[str, Any]) -> dict[str, Any]:
    p = sim["physics"]
    return {k: p[k] for k in ("timestep", "impratio", "noslip_iterations", "iterations")}


def object_source(row: Mapping[str, Any], root: str | Path = ".") -> str:
    path = Path(str(row["model_path"]))
    return str(path if path.is_absolute() else Path(root) / path)


PRIMITIVES = {  # object_id: (class, kind, size, split)
    "can_prim_00": ("can", "can", (0.033, 0.06), "train"),
    "box_prim_00": ("box", "box", (0.03, 0.04, 0.06), "train"),
    "ball_prim_00": ("ball", "sphere", (0.033,), "train"),
    "can_prim_01": ("can", "can", (0.037, 0.055), "test"),
    "box_prim_01": ("box", "box", (0.025, 0.05, 0.04), "test"),
}


def write_primitive_objects(folder: str | Path) -> pd.DataFrame:
    """model.xml files of a few primitives under `folder` and their catalogue (the objects stage's columns)."""
    folder = Path(folder)
    rows = []
    for oid, (cls, kind, size, split) in PRIMITIVES.items():
        path = folder / oid / "model.xml"
        path.parent.mkdir(parents=True, exist_ok=True)
        lo, hi = WEIGHT_RANGES_G[cls]
        with atomic_path(path) as tmp:
            tmp.write_text(S.primitive_object_xml(kind, size, mass=(lo + hi) / 2000, name=oid))
        rows.append(
            {
                "object_id": oid,
                "class_name": cls,
                "split": split,
                "placement": "upright_turn",
                "weight_min_g": float(lo),
                "weight_max_g": float(hi),
                "model_path": str(path),
            }
        )
    return pd.DataFrame(rows)


def load_catalog(path: str | Path) -> pd.DataFrame:
    """The object catalogue: the objects stage's checked loader, or (primitive stand-ins) a plain read that needs
    object_id, class_name, model_path."""
    try:
        return objects_catalog(path)
    except ValueError:
        table = read_parquet(path)
        missing = {"object_id", "class_name", "model_path"} - set(table.columns)
        if missing:
            raise ValueError(f"{path}: not an object catalogue, missing {sorted(missing)}") from None
        return table
