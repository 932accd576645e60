"""Approximate convex decomposition of each object and its MuJoCo model (thesis Section 5.4, Figure 5.10).

MuJoCo collides convex shapes, so every object is split into convex parts. The thesis used V-HACD (2-120 parts per
object); here CoACD (Wei et al. 2022, V-HACD's successor, collision-aware: it cuts where the concavity exceeds
`threshold`, a fraction of the bounding-box diagonal). The parameters come from the config (`objects.coacd`).

The MuJoCo model (`model.xml`, contract in docs/objects.md) is standalone: one `<mesh>` per part, a body `object`
with a freejoint `object_free`, one mesh geom per part with a mass proportional to the part's volume, so MuJoCo
derives the body's inertia from the parts.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from xml.sax.saxutils import quoteattr

import numpy as np
import pyarrow as pa
import trimesh

from pipeline.core.atomic import atomic_path
from pipeline.core.formats import write_json
from pipeline.objects.classes import WEIGHT_RANGES_G
from pipeline.objects.meshes import write_mesh

#: CoACD's own defaults (coacd.run_coacd) except where the config overrides them.
COACD_DEFAULTS = {
    "threshold": 0.05,
    "max_convex_hull": -1,
    "preprocess_mode": "auto",
    "preprocess_resolution": 50,
    "resolution": 2000,
    "mcts_nodes": 20,
    "mcts_iterations": 150,
    "mcts_max_depth": 3,
    "merge": True,
    "seed": 0,
}
MIN_PART_VOLUME = 1e-9  # m^3 (1 mm^3): slivers below this give MuJoCo degenerate inertia


@dataclass
class Decomposition:
    parts: list[trimesh.Trimesh]
    seconds: float  # wall clock
    params: dict[str, Any]
    cpu_seconds: float = float("nan")  # CPU time of the CoACD child: independent of other jobs on the machine


def _run_coacd(vertices: np.ndarray, faces: np.ndarray, kw: Mapping[str, Any]) -> list[tuple[np.ndarray, np.ndarray]]:
    import coacd

    coacd.set_log_level("error")
    return [
        (np.asarray(v, float), np.asarray(f, np.int64)) for v, f in coacd.run_coacd(coacd.Mesh(vertices, faces), **kw)
    ]


def _coacd_in_child(vertices: np.ndarray, faces: np.ndarray, kw: Mapping[str, Any]):
    """Run CoACD in a forked child: a C++ abort inside it (seen with preprocess_mode="auto" on some watertight
    meshes: "std::logic_error: unexpected code path") then fails one attempt instead of the whole job.
    Parts come back through an .npz file (no pickle). Returns (parts or None when the child died, CPU seconds)."""
    import multiprocessing as mp
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "parts.npz"

        def child() -> None:
            parts = _run_coacd(vertices, faces, kw)
            arrays = {f"v{k}": v for k, (v, _) in enumerate(parts)} | {f"f{k}": f for k, (_, f) in enumerate(parts)}
            np.savez(out, n=np.array(len(parts)), **arrays)

        import resource

        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        proc = mp.get_context("fork").Process(target=child)
        proc.start()
        proc.join()
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
        if proc.exitcode != 0 or not out.exists():
            return None, cpu
        with np.load(out, allow_pickle=False) as z:
            return [(z[f"v{k}"], z[f"f{k}"]) for k in range(int(z["n"]))], cpu


def convex_decomposition(mesh: trimesh.Trimesh, params: Mapping[str, Any] | None = None,
                         isolate: bool = True) -> Decomposition:  # fmt: skip
    """CoACD on a watertight mesh: convex parts (trimesh, closed hulls) and the wall-clock seconds it took.

    With `isolate`, CoACD runs in a child process; if it crashes, it is retried with the manifold pre-processing
    switched and the next seed (recorded in `params["attempt"]`), and an error names the object's mesh otherwise.
    """
    kw = {**COACD_DEFAULTS, **(params or {})}
    vertices, faces = np.asarray(mesh.vertices, float), np.asarray(mesh.faces, np.int64)
    start = time.perf_counter()
    cpu = 0.0
    if not isolate:
        t_cpu = time.process_time()
        raw = _run_coacd(vertices, faces, kw)
        cpu = time.process_time() - t_cpu
    else:
        flip = {"auto": "off", "off": "on", "on": "off"}
        tries = [kw, {**kw, "preprocess_mode": flip[kw["preprocess_mode"]], "seed": kw["seed"] + 1},
                 {**kw, "preprocess_mode": "off", "seed": kw["seed"] + 2}]  # fmt: skip
        raw = None
        for attempt, trial in enumerate(tries):
            raw, used = _coacd_in_child(vertices, faces, trial)
            cpu += used
            if raw is not None:
                kw = {**trial, "attempt": attempt}
                break
        if raw is None:
            raise RuntimeError(f"CoACD crashed {len(tries)} times on this mesh ({len(faces)} faces); try other "
                               "objects.coacd settings")  # fmt: skip
    seconds = time.perf_counter() - start
    parts = []
    for verts, fcs in raw:
        part = trimesh.Trimesh(verts, fcs, process=True)
        if len(part.vertices) >= 4:
            part = part.convex_hull  # CoACD's hulls are convex already; this fixes winding and closes them
            if part.volume > MIN_PART_VOLUME:
                parts.append(part)
    if not parts:  # everything was a sliver: the hull of the whole mesh is the safe fallback
        parts = [mesh.convex_hull]
    return Decomposition(parts, seconds, kw, cpu)


def reference_mass_kg(class_name: str) -> float:
    """Middle of the Table 5.1 weight range of the class, in kg (the scene sets the real mass)."""
    lo, hi = WEIGHT_RANGES_G[class_name]
    return (lo + hi) / 2 / 1000.0


def mjcf(object_id: str, part_files: list[str], part_volumes: list[float], mass_kg: float,
         friction: tuple[float, float, float] = (0.75, 0.005, 0.0001)) -> str:  # fmt: skip
    """The standalone MJCF text of one object (docs/objects.md): parts as mesh geoms, mass split by volume."""
    vol = np.asarray(part_volumes, float)
    masses = mass_kg * vol / vol.sum()
    fr = " ".join(f"{f:g}" for f in friction)
    assets = "\n".join(
        f'    <mesh name="{object_id}_part_{k:03d}" file={quoteattr(f)}/>' for k, f in enumerate(part_files)
    )
    geoms = "\n".join(
        f'      <geom name="object_part_{k:03d}" type="mesh" mesh="{object_id}_part_{k:03d}" mass="{m:.6g}" '
        f'contype="1" conaffinity="1" condim="4" friction="{fr}" rgba="0.8 0.7 0.55 1"/>'
        for k, m in enumerate(masses)
    )
    return (
        f'<mujoco model="{object_id}">\n'
        '  <compiler angle="radian"/>\n'
        f"  <asset>\n{assets}\n  </asset>\n"
        "  <worldbody>\n"
        '    <body name="object">\n'
        '      <freejoint name="object_free"/>\n'
        f"{geoms}\n"
        "    </body>\n"
        "  </worldbody>\n"
        "</mujoco>\n"
    )


def write_asset(object_id: str, class_name: str, dec: Decomposition, out_dir: str | Path,
                mass_kg: float | None = None) -> dict[str, Any]:  # fmt: skip
    """Write convex/part_NNN.obj, model.xml and decomposition.json under `out_dir`; check the model compiles.

    A part MuJoCo refuses (degenerate after its own hull computation) is dropped and the model rewritten.
    """
    import mujoco

    out = Path(out_dir)
    convex = out / "convex"
    convex.mkdir(parents=True, exist_ok=True)
    for old in convex.glob("part_*.obj"):
        old.unlink()
    files, vols = [], []
    for k, part in enumerate(dec.parts):
        rel = f"convex/part_{k:03d}.obj"
        write_mesh(part, out / rel)
        files.append(rel)
        vols.append(float(part.volume))
    mass = reference_mass_kg(class_name) if mass_kg is None else mass_kg
    keep = list(range(len(files)))
    for _ in range(len(files)):
        text = mjcf(object_id, [files[k] for k in keep], [vols[k] for k in keep], mass)
        with atomic_path(out / "model.xml", suffix=".xml") as tmp:
            tmp.write_text(text)
        try:
            model = mujoco.MjModel.from_xml_path(str(out / "model.xml"))
            break
        except ValueError as err:
            bad = [k for k in keep if f"{object_id}_part_{k:03d}" in str(err) or f"part_{k:03d}.obj" in str(err)]
            if not bad or len(keep) == 1:
                raise
            keep.remove(bad[0])
    for k in set(range(len(files))) - set(keep):
        (out / files[k]).unlink()
    stats = {
        "object_id": object_id,
        "class_name": class_name,
        "n_parts": len(keep),
        "seconds": round(dec.seconds, 4),
        "cpu_seconds": round(dec.cpu_seconds, 4),
        "parts_volume": float(sum(vols[k] for k in keep)),
        "reference_mass_kg": mass,
        "body_mass_kg": float(model.body_mass[1]),
        "coacd": dec.params,
    }
    write_json(stats, out / "decomposition.json")
    return stats


def object_spec(model_path: str | Path):
    """The object's model as a `mujoco.MjSpec` with absolute mesh paths, ready to attach into a scene."""
    import mujoco

    model_path = Path(model_path).resolve()
    spec = mujoco.MjSpec.from_file(str(model_path))
    for mesh in spec.meshes:
        if not Path(mesh.file).is_absolute():
            mesh.file = str(model_path.parent / mesh.file)
    spec.meshdir = ""
    return spec


def drop_test(model_path: str | Path, height: float = 0.03, seconds: float = 2.5, timestep: float = 0.002,
              tilt: float = 0.0) -> dict[str, float]:  # fmt: skip
    """Drop the object on a table (a plane at z = 0) from `height` and simulate; the outcome as numbers.

    Settings of docs/architecture.md section 6.1 (implicitfast, elliptic cones, Newton, impratio 10). Rest = small
    linear and angular speed at the end; `exploded` = NaN/inf state, MuJoCo warnings, or a flight far away.
    """
    import mujoco

    spec = object_spec(model_path)
    spec.option.timestep = timestep
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = 10
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[1, 1, 0.01], friction=[0.75, 0.005, 0.0001])
    body = spec.body("object")
    body.pos = [0, 0, height]
    if tilt:
        body.quat = [np.cos(tilt / 2), np.sin(tilt / 2), 0, 0]
    model = spec.compile()
    data = mujoco.MjData(model)
    steps = int(round(seconds / timestep))
    max_speed = 0.0
    for _ in range(steps):
        mujoco.mj_step(model, data)
        max_speed = max(max_speed, float(np.linalg.norm(data.qvel[:3])))
    finite = bool(np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel)))
    warnings = int(sum(w.number for w in data.warning))
    pos = np.array(data.qpos[:3])
    return {
        "final_speed": float(np.linalg.norm(data.qvel[:3])) if finite else float("inf"),
        "final_angular_speed": float(np.linalg.norm(data.qvel[3:6])) if finite else float("inf"),
        "max_speed": max_speed,
        "displacement": float(np.linalg.norm(pos[:2])) if finite else float("inf"),
        "final_z": float(pos[2]) if finite else float("nan"),
        "warnings": warnings,
        "exploded": float((not finite) or warnings > 0 or (not finite or np.linalg.norm(pos) > 1.0)),
    }


DECOMPOSITION_SCHEMA = pa.schema(
    [
        ("object_id", "string"),
        ("class_name", "string"),
        ("n_parts", "int32"),
        ("seconds", "float64"),
        ("cpu_seconds", "float64"),
        ("parts_volume", "float64"),
        ("reference_mass_kg", "float64"),
        ("drop_final_speed", "float64"),
        ("drop_exploded", "bool"),
        ("coacd_threshold", "float64"),
    ]
)


def stats_row(stats: Mapping[str, Any]) -> dict[str, Any]:
    """One row of `decomposition.parquet` from a `decomposition.json`."""
    drop = stats.get("drop", {})
    return {
        "object_id": stats["object_id"],
        "class_name": stats["class_name"],
        "n_parts": int(stats["n_parts"]),
        "seconds": float(stats["seconds"]),
        "cpu_seconds": float(stats.get("cpu_seconds", float("nan"))),
        "parts_volume": float(stats["parts_volume"]),
        "reference_mass_kg": float(stats["reference_mass_kg"]),
        "drop_final_speed": float(drop.get("final_speed", float("nan"))),
        "drop_exploded": bool(drop.get("exploded", 0.0)),
        "coacd_threshold": float(stats["coacd"]["threshold"]),
    }
