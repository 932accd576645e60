"""The 20-class 3D object set of thesis Section 5.4 (Figure 5.7, Table 5.1), generated procedurally.

The thesis's 294-object model set is not public, so every object is built here from a seeded recipe: revolved
profiles (bottles, cans, cups, mugs, bowls, plates, pans, teapots, jugs, funnels, shakers), tubes swept along
curves (handles, spouts, utensil handles), convex hulls (blades, boxes, plates of utensils) and tori (scissors rings),
joined with exact mesh booleans (manifold3d through trimesh). Each class has several templates (variants) and
continuous parameters (radii, heights, wall thickness, handle shapes, aspect ratios), so objects of one class are
genuinely different shapes, not one template rescaled.

Conventions (docs/objects.md):
- metres; object frame z up, lowest point at z = 0, x-y centred on the footprint's box; upright (stable) pose;
- utensils (fork, spoon, spatula, knife, scissors) stand along z, handle down, to stand in a cup of water (5.4);
- reference size: the largest extent stays <= `max_extent` (0.225 m), so at the scene scale 1.1 of Section 5.4
  every object fits a 0.25 m cube and the grasp aperture of a human-sized hand.

External meshes (a folder of OBJ/STL and a CSV of file, class, split) are repaired where trimesh can and otherwise
rejected with a recorded reason (`import_external`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
import trimesh
from scipy.interpolate import PchipInterpolator

from pipeline.core.io import derive_seed, read_parquet

#: The 20 classes of Section 5.4, in the order of its list; the index is the class label.
CLASSES = [
    "bottle", "bowl", "can", "box", "cup", "mug", "pan", "shaker", "plate", "fork",
    "spoon", "spatula", "knife", "teapot", "teacup", "ball", "dustpan", "scissors", "funnel", "jug",
]  # fmt: skip

#: Table 5.1: weight range of each class in grams (uniform per scene).
WEIGHT_RANGES_G: dict[str, tuple[float, float]] = {
    "bottle": (30, 70), "bowl": (50, 400), "box": (50, 500), "can": (200, 400), "cup": (30, 330),
    "fork": (40, 80), "pan": (150, 450), "plate": (40, 80), "scissors": (50, 150), "shaker": (100, 160),
    "spatula": (40, 80), "spoon": (40, 80), "teacup": (150, 250), "teapot": (500, 800), "jug": (80, 200),
    "knife": (50, 150), "mug": (250, 350), "funnel": (40, 80), "ball": (50, 70), "dustpan": (100, 150),
}  # fmt: skip

#: Section 5.4: thin, long objects stand in a cup of water; mugs and cups take any orientation (DESIGN.md 5).
IN_WATER_CUP = {"fork", "spoon", "spatula", "knife", "scissors"}
RANDOM_POSE = {"mug", "cup"}

#: The thesis profile's class sizes: 294 objects, 1 (dustpan) to 25 (bottles) per class (Section 5.4).
THESIS_COUNTS = {
    "bottle": 25, "bowl": 20, "can": 20, "box": 22, "cup": 18, "mug": 22, "pan": 14, "shaker": 14, "plate": 16,
    "fork": 14, "spoon": 16, "spatula": 12, "knife": 14, "teapot": 12, "teacup": 14, "ball": 10, "dustpan": 1,
    "scissors": 8, "funnel": 8, "jug": 14,
}  # fmt: skip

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
        ("model_path", pa.string()),
        ("n_vertices", pa.int32()),
        ("n_faces", pa.int32()),
        ("seed", pa.int64()),
    ]
)

REJECTED_SCHEMA = pa.schema(
    [("file", pa.string()), ("class_name", pa.string()), ("split", pa.string()), ("reason", pa.string())]
)


class MeshError(ValueError):
    """A mesh that cannot become a valid object (the message is the recorded rejection reason)."""


def placement_rule(class_name: str) -> str:
    """Placement of Section 5.4 / DESIGN.md 5: `in_water_cup`, `random` or `upright_turn`."""
    if class_name in IN_WATER_CUP:
        return "in_water_cup"
    if class_name in RANDOM_POSE:
        return "random"
    return "upright_turn"


# ----------------------------------------------------------------------------------------------
# Geometry helpers
# ----------------------------------------------------------------------------------------------
SECTIONS = 48  # around a revolved profile: smooth enough for 28-128 px silhouettes, small for CoACD


def _u(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(rng.uniform(lo, hi))


def _smooth_profile(z_ctrl, r_ctrl, n: int = 40) -> tuple[np.ndarray, np.ndarray]:
    """Radius as a monotone-cubic (PCHIP, no overshoot) function of height through control points."""
    z_ctrl = np.asarray(z_ctrl, float)
    r_ctrl = np.asarray(r_ctrl, float)
    z = np.linspace(z_ctrl[0], z_ctrl[-1], n)
    return z, np.maximum(PchipInterpolator(z_ctrl, r_ctrl)(z), 1e-4)


def solid_of_revolution(z: np.ndarray, r: np.ndarray, sections: int | None = None, close_bottom=True, close_top=True):
    """A closed solid: the region under radius r(z), z from bottom to top, revolved about the z axis."""
    pts = list(zip(r, z))
    if close_bottom:
        pts = [(0.0, z[0])] + pts
    if close_top:
        pts = pts + [(0.0, z[-1])]
    mesh = trimesh.creation.revolve(np.asarray(pts), sections=sections or SECTIONS)
    return _clean(mesh)


def _offset_inward(z: np.ndarray, r: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
    """Offset a wall profile (r(z) going up) by thickness t towards the axis, along the 2D normal."""
    dr, dz = np.gradient(r), np.gradient(z)
    norm = np.hypot(dr, dz) + 1e-12
    # inward normal of a curve going up: (-dz, dr) / |.|
    return z + t * dr / norm, r - t * dz / norm


def vessel(z: np.ndarray, r: np.ndarray, wall: float, bottom: float, sections: int | None = None):
    """(outer solid, cavity): an open-top vessel is `outer - cavity` (after adding handles to `outer`).

    The cavity is the outer profile offset inward by `wall` and lifted by `bottom`, extended above the rim, so a
    handle unioned to the outer solid never pokes into the inside.
    """
    outer = solid_of_revolution(z, r, sections)
    zi, ri = _offset_inward(z, r, wall)
    keep = zi >= bottom
    zi, ri = zi[keep], ri[keep]
    zi = np.concatenate([[bottom], zi, [z[-1] + 0.05]])
    ri = np.concatenate([[ri[0]], ri, [ri[-1]]])
    cavity = solid_of_revolution(zi, np.maximum(ri, 1e-3), sections)
    return outer, cavity


def tube(path: np.ndarray, rx, ry=None, sections: int = 16) -> trimesh.Trimesh:
    """A closed tube swept along a 3D polyline, elliptical section (rx, ry may vary along the path), capped ends.

    The section frame is parallel-transported along the path (no twist), so flat handles stay flat.
    """
    path = np.asarray(path, float)
    n = len(path)
    rx = np.broadcast_to(np.asarray(rx, float), (n,))
    ry = rx if ry is None else np.broadcast_to(np.asarray(ry, float), (n,))
    tang = np.gradient(path, axis=0)
    tang /= np.linalg.norm(tang, axis=1, keepdims=True)
    ref = np.array([0.0, 1.0, 0.0]) if abs(tang[0][1]) < 0.9 else np.array([1.0, 0.0, 0.0])
    normal = np.cross(tang[0], ref)
    normal /= np.linalg.norm(normal)
    normals = [normal]
    for i in range(1, n):
        v = normals[-1] - np.dot(normals[-1], tang[i]) * tang[i]
        normals.append(v / np.linalg.norm(v))
    normals = np.array(normals)
    binormals = np.cross(tang, normals)
    phi = np.linspace(0, 2 * np.pi, sections, endpoint=False)
    ring = (
        path[:, None, :]
        + (rx[:, None, None] * np.cos(phi)[None, :, None]) * normals[:, None, :]
        + (ry[:, None, None] * np.sin(phi)[None, :, None]) * binormals[:, None, :]
    )
    verts = np.vstack([ring.reshape(-1, 3), path[0], path[-1]])
    faces = []
    for i in range(n - 1):
        for j in range(sections):
            a, b = i * sections + j, i * sections + (j + 1) % sections
            c, d = a + sections, b + sections
            faces += [[a, b, d], [a, d, c]]
    c0, c1 = n * sections, n * sections + 1
    for j in range(sections):
        faces.append([c0, (j + 1) % sections, j])
        faces.append([c1, (n - 1) * sections + j, (n - 1) * sections + (j + 1) % sections])
    return _clean(trimesh.Trimesh(verts, np.array(faces), process=True))


def hull(points) -> trimesh.Trimesh:
    return trimesh.convex.convex_hull(np.asarray(points, float))


def rounded_box(size, radius: float, n: int = 2) -> trimesh.Trimesh:
    """Box with rounded edges: convex hull of eight spheres."""
    size = np.asarray(size, float)
    radius = float(min(radius, size.min() / 2 - 1e-4))
    sphere = trimesh.creation.icosphere(subdivisions=n, radius=max(radius, 1e-4)).vertices
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * (size / 2 - radius)
    return hull((corners[:, None, :] + sphere[None]).reshape(-1, 3))


def ellipsoid(a: float, b: float, c: float, subdivisions: int = 3) -> trimesh.Trimesh:
    m = trimesh.creation.icosphere(subdivisions=subdivisions)
    m.apply_scale([a, b, c])
    return m


def prism(outline_xz: np.ndarray, thickness: float) -> trimesh.Trimesh:
    """Convex plate: hull of a 2D outline in the x-z plane, thickness along y (blades, flippers)."""
    o = np.asarray(outline_xz, float)
    pts = np.vstack([np.c_[o[:, 0], np.full(len(o), -thickness / 2), o[:, 1]],
                     np.c_[o[:, 0], np.full(len(o), thickness / 2), o[:, 1]]])  # fmt: skip
    return hull(pts)


def arc(center, radius: float, a0: float, a1: float, n: int = 20, squash: float = 1.0):
    """Points on a circular arc (angles in radians) in the x-z plane through `center`; x scaled by `squash`."""
    t = np.linspace(a0, a1, n)
    c = np.asarray(center, float)
    return np.c_[c[0] + squash * radius * np.cos(t), np.full(n, c[1]), c[2] + radius * np.sin(t)]


def _clean(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    mesh.merge_vertices()
    mesh.update_faces(mesh.nondegenerate_faces())
    mesh.update_faces(mesh.unique_faces())
    mesh.remove_unreferenced_vertices()
    trimesh.repair.fix_normals(mesh)
    return mesh


# Boolean results come back from manifold3d as exact manifolds: no vertex merging or face dropping afterwards
# (merging near-coincident vertices there can create non-manifold edges).
def union(*meshes: trimesh.Trimesh) -> trimesh.Trimesh:
    return trimesh.boolean.union(list(meshes), engine="manifold")


def difference(a: trimesh.Trimesh, *b: trimesh.Trimesh) -> trimesh.Trimesh:
    return trimesh.boolean.difference([a, *b], engine="manifold")


def intersection(*meshes: trimesh.Trimesh) -> trimesh.Trimesh:
    return trimesh.boolean.intersection(list(meshes), engine="manifold")


def _rot(axis, angle: float) -> np.ndarray:
    return trimesh.transformations.rotation_matrix(angle, axis)


def _moved(mesh: trimesh.Trimesh, transform=None, translate=None) -> trimesh.Trimesh:
    m = mesh.copy()
    if transform is not None:
        m.apply_transform(transform)
    if translate is not None:
        m.apply_translation(translate)
    return m


def _handle_path(kind: str, x0: float, z_top: float, z_bot: float, reach: float, n: int = 24) -> np.ndarray:
    """Side-handle centre line in the x-z plane, from the wall at z_top out by `reach` and back at z_bot.

    kinds: `C` (semi-ellipse), `D` (straight outer bar, rounded corners), `ear` (small loop, upper part).
    The ends start 3 mm inside the wall so the union is solid.
    """
    x_in = x0 - 0.003
    zc, h = (z_top + z_bot) / 2, (z_top - z_bot) / 2
    if kind == "C":
        t = np.linspace(np.pi / 2, -np.pi / 2, n)
        return np.c_[x_in + (reach + 0.003) * np.cos(t), np.zeros(n), zc + h * np.sin(t)]
    if kind == "D":
        k = n // 4
        top = np.c_[np.linspace(x_in, x_in + reach * 0.6, k), np.zeros(k), np.full(k, z_top)]
        c1 = arc([x_in + reach * 0.6, 0, z_top - 0.4 * reach], 0.4 * reach, np.pi / 2, 0, n=k)
        bar = np.c_[np.full(k, x_in + reach), np.zeros(k), np.linspace(z_top - 0.4 * reach, z_bot + 0.4 * reach, k)]
        c2 = arc([x_in + reach * 0.6, 0, z_bot + 0.4 * reach], 0.4 * reach, 0, -np.pi / 2, n=k)
        bot = np.c_[np.linspace(x_in + reach * 0.6, x_in, k), np.zeros(k), np.full(k, z_bot)]
        pts = np.vstack([top, c1[1:], bar[1:], c2[1:], bot[1:]])
        return _resample(pts, n * 2)
    if kind == "ear":
        t = np.linspace(np.pi * 0.6, -np.pi * 0.4, n)
        return np.c_[x_in + (reach + 0.003) * np.cos(t) * 1.0, np.zeros(n), zc + h * np.sin(t)]
    raise ValueError(kind)


def _resample(pts: np.ndarray, n: int) -> np.ndarray:
    """Points evenly spaced by arc length along a polyline (drops duplicates that would break a tube)."""
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    s = np.concatenate([[0], np.cumsum(seg)])
    keep = np.concatenate([[True], seg > 1e-9])
    s, pts = s[keep], pts[keep]
    t = np.linspace(0, s[-1], n)
    return np.c_[[np.interp(t, s, pts[:, k]) for k in range(3)]].T


def _side_handle(rng, kind, x0, z_top, z_bot, reach, thick, flat) -> trimesh.Trimesh:
    path = _handle_path(kind, x0, z_top, z_bot, reach)
    return tube(path, rx=thick * flat, ry=thick, sections=14)


# ----------------------------------------------------------------------------------------------
# The 20 class recipes: (rng, variant index) -> (mesh, variant name)
# ----------------------------------------------------------------------------------------------
def _bottle(rng, v):
    kind = ["water", "wine", "soda", "flask", "sauce"][v % 5]
    H = _u(rng, 0.17, 0.22) if kind != "sauce" else _u(rng, 0.14, 0.18)
    R = _u(rng, 0.028, 0.036) if kind != "sauce" else _u(rng, 0.032, 0.042)
    rn = _u(rng, 0.010, 0.015)
    cap_h = _u(rng, 0.012, 0.022)
    neck_top = H - cap_h
    if kind == "wine":
        zs, rs = [0, 0.01, 0.55 * H, 0.68 * H, 0.75 * H, neck_top], [R * 0.95, R, R, 0.6 * R, rn * 1.1, rn]
    elif kind == "soda":
        w = _u(rng, 0.8, 0.9)
        zs = [0, 0.01, 0.25 * H, 0.45 * H, 0.62 * H, 0.8 * H, neck_top]
        rs = [R * 0.9, R, R, w * R, R, 0.55 * R, rn]
    elif kind == "sauce":
        zs, rs = [0, 0.01, 0.5 * H, 0.75 * H, 0.85 * H, neck_top], [R * 0.95, R, R * 0.98, 0.6 * R, rn * 1.2, rn]
    else:  # water / flask: rounded shoulder
        sh = _u(rng, 0.55, 0.7)
        zs, rs = [0, 0.012, sh * H, (sh + 0.12) * H, 0.85 * H, neck_top], [R * 0.9, R, R, 0.7 * R, rn * 1.15, rn]
    z, r = _smooth_profile(zs, rs, 48)
    body = solid_of_revolution(z, r)
    cap = solid_of_revolution(*_smooth_profile([neck_top - 0.004, H], [rn + 0.0015, rn + 0.0012], 4))
    mesh = union(body, cap)
    if kind == "flask":  # flattened section
        mesh.apply_scale([1.0, _u(rng, 0.55, 0.75), 1.0])
    return mesh, kind


def _bowl(rng, v):
    kind = ["round", "conical", "straight", "footed"][v % 4]
    R = _u(rng, 0.06, 0.1)
    H = _u(rng, 0.45, 0.75) * R
    rb = _u(rng, 0.35, 0.55) * R
    if kind == "round":
        zs, rs = [0, 0.2 * H, 0.6 * H, H], [rb, rb + 0.45 * (R - rb), rb + 0.85 * (R - rb), R]
    elif kind == "conical":
        zs, rs = [0, H], [rb, R]
    elif kind == "straight":
        zs, rs = [0, 0.15 * H, H], [rb * 1.3, R * 0.95, R]
    else:
        f = _u(rng, 0.008, 0.015)
        zs, rs = [0, f, f + 0.001, f + 0.3 * H, H], [rb * 0.9, rb * 0.9, rb, rb + 0.6 * (R - rb), R]
    z, r = _smooth_profile(zs, rs, 32)
    outer, cavity = vessel(z, r, _u(rng, 0.003, 0.005), _u(rng, 0.004, 0.008))
    return difference(outer, cavity), kind


def _can(rng, v):
    kind = ["soda", "tin", "slim", "food_ribbed"][v % 4]
    if kind == "soda":
        R, H = _u(rng, 0.031, 0.034), _u(rng, 0.11, 0.125)
        zs, rs = [0, 0.004, 0.012, 0.85 * H, 0.97 * H, H], [R * 0.85, R * 0.95, R, R, 0.84 * R, 0.83 * R]
    elif kind == "slim":
        R, H = _u(rng, 0.026, 0.029), _u(rng, 0.13, 0.16)
        zs, rs = [0, 0.004, 0.01, 0.9 * H, 0.97 * H, H], [R * 0.85, R * 0.95, R, R, 0.86 * R, 0.85 * R]
    else:
        R, H = _u(rng, 0.036, 0.05), _u(rng, 0.06, 0.125)
        zs, rs = [0, 0.003, 0.006, H - 0.006, H - 0.003, H], [R * 0.96, R * 1.02, R, R, R * 1.02, R * 0.96]
    z, r = _smooth_profile(zs, rs, 48)
    if kind == "food_ribbed":  # shallow beads rolled into the wall
        n_rib = int(rng.integers(3, 7))
        band = (z > 0.012) & (z < H - 0.012)
        r = np.where(band, r - 0.0012 * np.sin(np.pi * n_rib * (z - 0.012) / (H - 0.024)) ** 2, r)
    return solid_of_revolution(z, r), kind


def _box(rng, v):
    kind = ["sharp", "rounded", "lidded", "carton", "flat"][v % 5]
    a = _u(rng, 0.035, 0.09)
    b = _u(rng, max(a, 0.05), 0.16)
    c = _u(rng, 0.04, 0.2)
    if kind == "flat":  # a chocolate box lying flat
        a, b, c = _u(rng, 0.07, 0.12), _u(rng, 0.12, 0.2), _u(rng, 0.02, 0.045)
    size = np.array([b, a, c])
    if kind == "sharp":
        m = rounded_box(size, 0.0015, 1)
    elif kind in ("rounded", "flat"):
        m = rounded_box(size, _u(rng, 0.004, 0.012), 2)
    elif kind == "lidded":
        lid_h = _u(rng, 0.012, 0.03)
        base = rounded_box(size - [0, 0, lid_h * 0.5], 0.002, 1)
        lid = rounded_box([b + 0.003, a + 0.003, lid_h], 0.002, 1)
        lid.apply_translation([0, 0, (c - lid_h) / 2])
        base.apply_translation([0, 0, -lid_h * 0.25])
        m = union(base, lid)
    else:  # carton with a gable top
        gable = _u(rng, 0.015, 0.03)
        body = rounded_box(size, 0.002, 1)
        ridge = hull(np.array([[sx * b / 2, sy * a / 2, c / 2 - 0.001] for sx in (-1, 1) for sy in (-1, 1)]
                              + [[sx * b / 2, 0, c / 2 + gable] for sx in (-1, 1)]))  # fmt: skip
        fin = rounded_box([b, 0.004, 0.012], 0.001, 1)
        fin.apply_translation([0, 0, c / 2 + gable + 0.004])
        m = union(body, ridge, fin)
    return m, kind


def _cup(rng, v):
    kind = ["paper", "tumbler", "plastic", "stemless"][v % 4]
    if kind == "paper":
        rt, rb, H = _u(rng, 0.035, 0.045), _u(rng, 0.023, 0.03), _u(rng, 0.08, 0.12)
        zs, rs, wall, bot = [0, H], [rb, rt], 0.0025, 0.004
    elif kind == "tumbler":
        rt, H = _u(rng, 0.03, 0.04), _u(rng, 0.08, 0.14)
        zs, rs, wall, bot = [0, H], [rt * _u(rng, 0.85, 1.0), rt], 0.003, _u(rng, 0.008, 0.015)
    elif kind == "plastic":
        rt, rb, H = _u(rng, 0.04, 0.048), _u(rng, 0.025, 0.03), _u(rng, 0.09, 0.125)
        zs, rs, wall, bot = [0, 0.6 * H, H], [rb, rb + 0.55 * (rt - rb), rt], 0.0025, 0.004
    else:
        rt, H = _u(rng, 0.035, 0.042), _u(rng, 0.09, 0.12)
        zs, rs, wall, bot = [0, 0.2 * H, 0.7 * H, H], [0.7 * rt, rt * 1.02, rt * 1.05, rt * 0.9], 0.003, 0.006
    z, r = _smooth_profile(zs, rs, 32)
    outer, cavity = vessel(z, r, wall, bot)
    lip = trimesh.creation.torus(rs[-1] - wall / 2, wall * 0.9, major_sections=SECTIONS, minor_sections=8)
    lip.apply_translation([0, 0, H - wall])
    return difference(union(outer, lip), cavity), kind


def _mug_body(rng, kind, R, H):
    if kind == "straight":
        return [0, 0.004, H], [R * 0.95, R, R]
    if kind == "barrel":
        return [0, 0.004, 0.5 * H, H], [R * 0.88, R * 0.9, R * 1.06, R * 0.92]
    if kind == "tapered":
        return [0, 0.004, H], [R * 0.78, R * 0.8, R * 1.05]
    return [0, 0.004, 0.3 * H, H], [R * 1.0, R * 1.02, R * 1.0, R * 0.85]  # bulged bottom


def _mug(rng, v):
    body = ["straight", "barrel", "tapered", "bulged"][v % 4]
    handle = ["C", "D", "ear"][(v // 4 + v) % 3]
    R, H = _u(rng, 0.035, 0.045), _u(rng, 0.08, 0.115)
    zs, rs = _mug_body(rng, body, R, H)
    z, r = _smooth_profile(zs, rs, 32)
    outer, cavity = vessel(z, r, _u(rng, 0.0035, 0.005), _u(rng, 0.006, 0.01))
    x0 = float(np.interp(0.6 * H, z, r))
    if handle == "ear":
        zt, zb, reach = 0.85 * H, 0.45 * H, _u(rng, 0.018, 0.024)
    else:
        zt, zb, reach = _u(rng, 0.78, 0.88) * H, _u(rng, 0.15, 0.3) * H, _u(rng, 0.022, 0.032)
    h = _side_handle(rng, handle, x0, zt, zb, reach, _u(rng, 0.005, 0.0075), _u(rng, 0.6, 1.0))
    return difference(union(outer, h), cavity), f"{body}_{handle}"


def _pan(rng, v):
    kind = ["sauce", "fry", "milk"][v % 3]
    R = _u(rng, 0.055, 0.07)
    H = _u(rng, 0.045, 0.07) if kind != "fry" else _u(rng, 0.03, 0.045)
    flare = 1.0 if kind == "sauce" else _u(rng, 1.1, 1.25)
    z, r = _smooth_profile([0, 0.006, H], [R / flare * 0.97, R / flare, R], 24)
    outer, cavity = vessel(z, r, 0.003, 0.004)
    L = min(_u(rng, 0.07, 0.1), 0.215 - 2 * R)
    tilt = math.radians(_u(rng, 5, 25))
    s = np.linspace(0, 1, 16)
    x_start = R - 0.012
    path = np.c_[x_start + s * L * math.cos(tilt), np.zeros_like(s), 0.8 * H + s * L * math.sin(tilt)]
    rad = np.linspace(_u(rng, 0.006, 0.008), _u(rng, 0.008, 0.011), 16)
    handle = tube(path, rx=rad, ry=rad * _u(rng, 0.45, 0.7), sections=14)
    mesh = difference(union(outer, handle), cavity)
    if kind == "milk":  # pouring lip
        mesh = _pour_lip(mesh, H, _u(rng, 0.006, 0.01), direction=np.pi)
    return mesh, kind


def _pour_lip(mesh: trimesh.Trimesh, H: float, size: float, direction: float = 0.0) -> trimesh.Trimesh:
    """Pull the rim outward around azimuth `direction` (both walls move together, so topology is unchanged)."""
    v = mesh.vertices.copy()
    theta = np.arctan2(v[:, 1], v[:, 0])
    w = np.maximum(np.cos(theta - direction), 0) ** 12
    zf = np.clip((v[:, 2] - 0.6 * H) / (0.4 * H), 0, None) ** 2
    rad = np.hypot(v[:, 0], v[:, 1]) + 1e-12
    push = size * w * zf
    v[:, 0] += push * v[:, 0] / rad
    v[:, 1] += push * v[:, 1] / rad
    v[:, 2] += 0.4 * push
    return trimesh.Trimesh(v, mesh.faces, process=False)


def _shaker(rng, v):
    kind = ["cylinder", "waisted", "dome", "hourglass", "square"][v % 5]
    R, H = _u(rng, 0.017, 0.026), _u(rng, 0.07, 0.11)
    if kind == "square":
        body = rounded_box([2 * R, 2 * R, 0.75 * H], _u(rng, 0.003, 0.006), 2)
        body.apply_translation([0, 0, 0.375 * H])
        cap = solid_of_revolution(*_smooth_profile([0.75 * H - 0.002, 0.9 * H, H], [R * 0.9, R * 0.85, R * 0.5], 16))
        return union(body, cap), kind
    if kind == "cylinder":
        zs, rs = [0, 0.003, 0.75 * H, 0.76 * H, H - 0.004, H], [R * 0.95, R, R, R * 1.04, R * 1.04, R * 0.9]
    elif kind == "waisted":
        zs, rs = [0, 0.004, 0.45 * H, 0.8 * H, H], [R * 1.05, R * 1.08, R * 0.82, R, R * 0.7]
    elif kind == "dome":
        zs, rs = [0, 0.004, 0.65 * H, 0.85 * H, H], [R, R, R * 1.02, R * 0.8, R * 0.25]
    else:
        zs, rs = [0, 0.004, 0.5 * H, H - 0.004, H], [R * 1.1, R * 1.1, R * 0.7, R * 1.0, R * 0.95]
    z, r = _smooth_profile(zs, rs, 32)
    return solid_of_revolution(z, r), kind


def _plate(rng, v):
    kind = ["dinner", "soup", "side", "footed"][v % 4]
    R = _u(rng, 0.095, 0.11) if kind in ("dinner", "soup") else _u(rng, 0.075, 0.095)
    H = _u(rng, 0.03, 0.042) if kind == "soup" else _u(rng, 0.016, 0.026)
    rw = _u(rng, 0.55, 0.7) * R  # the well
    if kind == "footed":
        f = 0.006
        zs, rs = [0, f, f + 0.001, 0.6 * H, H], [rw * 0.7, rw * 0.7, rw * 0.8, rw + 0.1 * R, R]
    else:
        zs, rs = [0, 0.35 * H, 0.8 * H, H], [rw * 0.8, rw, rw + 0.6 * (R - rw), R]
    z, r = _smooth_profile(zs, rs, 28)
    outer, cavity = vessel(z, r, _u(rng, 0.004, 0.006), _u(rng, 0.004, 0.006))
    return difference(outer, cavity), kind


def _handle_z(rng, L: float, width: float, thick: float, bend: float = 0.0, n: int = 14):
    """A flat utensil handle along z from 0 to L (width along x, thickness along y), slightly bent in y."""
    s = np.linspace(0, 1, n)
    path = np.c_[np.zeros(n), bend * np.sin(np.pi * s), 0.002 + s * (L - 0.002)]
    wid = width * (0.75 + 0.35 * np.sin(np.pi * (0.15 + 0.6 * s)))  # wider near the grip end
    wid[-1] *= 0.6
    # for a path along z the tube's first section axis is x, so rx is the width
    return tube(path, rx=wid / 2, ry=np.full(n, thick / 2), sections=14)


def _fork(rng, v):
    kind = ["table", "dessert", "serving"][v % 3]
    L = _u(rng, 0.17, 0.21) if kind != "dessert" else _u(rng, 0.14, 0.16)
    hl = L * _u(rng, 0.6, 0.66)
    handle = _handle_z(rng, hl + 0.004, _u(rng, 0.012, 0.018), _u(rng, 0.003, 0.0045), _u(rng, 0.0, 0.004))
    n_tines = [4, 3, 2][v % 3] if kind != "table" else int(rng.integers(3, 5))
    head_w = _u(rng, 0.021, 0.027) if kind != "serving" else _u(rng, 0.018, 0.022)
    head_h = _u(rng, 0.014, 0.02)
    neck = prism([[-0.004, hl - 0.003], [0.004, hl - 0.003], [head_w / 2, hl + head_h], [-head_w / 2, hl + head_h]],
                 0.003)  # fmt: skip
    tl = L - hl - head_h
    gap = head_w / n_tines
    tines = []
    for k in range(n_tines):
        x = -head_w / 2 + gap * (k + 0.5)
        t = rounded_box([min(0.0032, gap * 0.6), 0.0028, tl + 0.002], 0.0008, 1)
        t.apply_translation([x, 0, hl + head_h + tl / 2 - 0.001])
        tines.append(t)
    return union(handle, neck, *tines), kind


def _spoon(rng, v):
    kind = ["table", "tea", "serving", "ladle_small"][v % 4]
    L = {"table": _u(rng, 0.17, 0.2), "tea": _u(rng, 0.13, 0.15), "serving": _u(rng, 0.2, 0.22),
         "ladle_small": _u(rng, 0.18, 0.215)}[kind]  # fmt: skip
    a = _u(rng, 0.022, 0.03) if kind != "tea" else _u(rng, 0.016, 0.02)  # bowl half-length
    b = a * _u(rng, 0.6, 0.75)
    c = _u(rng, 0.007, 0.011) if kind != "ladle_small" else _u(rng, 0.014, 0.02)
    hl = L - 2 * a + 0.004
    handle = _handle_z(rng, hl, _u(rng, 0.01, 0.016), _u(rng, 0.0028, 0.004), _u(rng, 0.002, 0.006))
    outer = ellipsoid(b, c, a)
    inner = ellipsoid(b - 0.0022, c - 0.0022, a - 0.0022)
    cut = trimesh.creation.box([3 * b, 2 * c, 3 * a])
    cut.apply_translation([0, -c + 0.0015, 0])  # keep the back half (y < 0.0015)
    bowl = difference(intersection(outer, cut), inner)
    bowl.apply_translation([0, 0.001, L - a])
    return union(handle, bowl), kind


def _spatula(rng, v):
    kind = ["turner", "slotted", "scraper"][v % 3]
    L = _u(rng, 0.19, 0.22)
    bl = _u(rng, 0.06, 0.08)
    bw = _u(rng, 0.05, 0.07) if kind != "scraper" else _u(rng, 0.04, 0.055)
    hl = L - bl
    handle = _handle_z(rng, hl + 0.01, _u(rng, 0.016, 0.022), _u(rng, 0.006, 0.01), 0.0)
    th = _u(rng, 0.0025, 0.0035)
    corner = _u(rng, 0.004, 0.012)
    outline = [[-0.008, hl - 0.005], [0.008, hl - 0.005], [bw / 2, hl + 0.25 * bl], [bw / 2, L - corner],
               [bw / 2 - corner, L], [-bw / 2 + corner, L], [-bw / 2, L - corner], [-bw / 2, hl + 0.25 * bl]]  # fmt: skip
    blade = prism(np.array(outline), th)
    if kind == "slotted":
        n = int(rng.integers(3, 5))
        sw = bw / (2 * n + 1)
        slots = []
        for k in range(n):
            s = trimesh.creation.box([sw * 0.8, th * 4, bl * 0.45])
            s.apply_translation([-bw / 2 + sw * (2 * k + 1.5), 0, hl + 0.55 * bl])
            slots.append(s)
        blade = difference(blade, *slots)
    return union(handle, blade), kind


def _knife(rng, v):
    kind = ["chef", "paring", "butter", "bread"][v % 4]
    L = {"chef": _u(rng, 0.2, 0.22), "paring": _u(rng, 0.16, 0.19), "butter": _u(rng, 0.17, 0.2),
         "bread": _u(rng, 0.2, 0.22)}[kind]  # fmt: skip
    hl = _u(rng, 0.085, 0.105)
    hw, ht = _u(rng, 0.016, 0.022), _u(rng, 0.01, 0.016)
    handle = rounded_box([hw, ht, hl], _u(rng, 0.003, 0.005), 2)
    handle.apply_translation([0, 0, hl / 2])
    bh = {"chef": _u(rng, 0.03, 0.04), "paring": _u(rng, 0.016, 0.022), "butter": _u(rng, 0.015, 0.02),
          "bread": _u(rng, 0.022, 0.028)}[kind]  # fmt: skip
    bl = L - hl
    spine = -hw / 2 + 0.002
    tip = [[spine, L]] if kind != "butter" else [[spine + 0.4 * bh, L], [spine + 0.8 * bh, L - 0.01]]
    outline = [[spine, hl - 0.004], [spine + bh, hl - 0.004], [spine + bh, hl + 0.5 * bl], *tip, [spine, L - 0.01]]
    blade = prism(np.array(outline), _u(rng, 0.002, 0.0028))
    return union(handle, blade), kind


def _teapot(rng, v):
    kind = ["round", "cylinder", "squat", "tall"][v % 4]
    R = _u(rng, 0.05, 0.065)
    H = {"round": 1.6 * R, "cylinder": 1.7 * R, "squat": 1.2 * R, "tall": 2.1 * R}[kind] * _u(rng, 0.9, 1.05)
    if kind == "cylinder":
        zs, rs = [0, 0.006, 0.85 * H, H], [0.9 * R, R, R, 0.5 * R]
    elif kind == "tall":
        zs, rs = [0, 0.006, 0.4 * H, 0.85 * H, H], [0.75 * R, 0.8 * R, R, 0.7 * R, 0.45 * R]
    else:
        zs, rs = [0, 0.006, 0.4 * H, 0.8 * H, H], [0.65 * R, 0.72 * R, R, 0.8 * R, 0.45 * R]
    z, r = _smooth_profile(zs, rs, 40)
    body = solid_of_revolution(z, r)
    knob = solid_of_revolution(*_smooth_profile([H - 0.003, H + 0.006, H + 0.016], [0.009, 0.006, 0.001], 10))
    # spout: a tapered tube from inside the body, curving up and out on the -x side
    zs0 = _u(rng, 0.25, 0.4) * H
    x0 = -float(np.interp(zs0, z, r)) + 0.012
    sl = _u(rng, 0.055, 0.075)
    s = np.linspace(0, 1, 16)
    path = np.c_[x0 - sl * 0.75 * np.sin(s * np.pi / 2), np.zeros(16), zs0 + 1.1 * sl * s**1.3]
    spout = tube(path, rx=np.linspace(_u(rng, 0.012, 0.016), _u(rng, 0.005, 0.007), 16), sections=14)
    xh = float(np.interp(0.6 * H, z, r))
    handle = _side_handle(rng, ["C", "D"][v % 2], xh, 0.85 * H, 0.3 * H, _u(rng, 0.025, 0.035),
                          _u(rng, 0.0055, 0.008), _u(rng, 0.6, 1.0))  # fmt: skip
    return union(body, knob, spout, handle), kind


def _teacup(rng, v):
    kind = ["classic", "tulip", "bowl"][v % 3]
    R, H = _u(rng, 0.038, 0.048), _u(rng, 0.05, 0.07)
    rf = _u(rng, 0.45, 0.6) * R
    f = _u(rng, 0.004, 0.007)
    if kind == "classic":
        zs, rs = [0, f, f + 0.001, 0.4 * H, H], [rf, rf, rf * 1.05, 0.85 * R, R]
    elif kind == "tulip":
        zs, rs = [0, f, f + 0.001, 0.45 * H, 0.8 * H, H], [rf, rf, rf * 1.05, 0.9 * R, 0.9 * R, R]
    else:
        zs, rs = [0, f, f + 0.001, 0.25 * H, H], [rf, rf, rf * 1.1, 0.85 * R, R]
    z, r = _smooth_profile(zs, rs, 32)
    outer, cavity = vessel(z, r, _u(rng, 0.0025, 0.0035), f + 0.003)
    x0 = float(np.interp(0.6 * H, z, r))
    h = _side_handle(rng, ["ear", "C"][v % 2], x0, 0.88 * H, 0.35 * H, _u(rng, 0.015, 0.022),
                     _u(rng, 0.0035, 0.005), _u(rng, 0.5, 0.8))  # fmt: skip
    return difference(union(outer, h), cavity), kind


def _ball(rng, v):
    kind = ["tennis", "soft"][v % 2]
    r = _u(rng, 0.032, 0.0345)
    m = trimesh.creation.icosphere(subdivisions=3, radius=r)
    if kind == "soft":  # a slightly squashed, softer ball
        m.apply_scale([1.0, 1.0, _u(rng, 0.93, 0.98)])
    return m, kind


def _dustpan(rng, v):
    W, D = _u(rng, 0.16, 0.2), _u(rng, 0.12, 0.15)
    wall_h, th = _u(rng, 0.035, 0.05), 0.003
    base = hull([[-W / 2, 0, 0], [W / 2, 0, 0], [-W / 2, D, 0], [W / 2, D, 0],
                 [-W / 2, 0, th], [W / 2, 0, th], [-W / 2, D, th + 0.006], [W / 2, D, th + 0.006]])  # fmt: skip
    back = rounded_box([W, th * 1.5, wall_h], 0.001, 1)
    back.apply_translation([0, D - th, wall_h / 2])
    sides = []
    for sx in (-1, 1):
        x = sx * (W / 2 - th / 2)
        sides.append(hull([[x - th / 2, 0.02, 0], [x + th / 2, 0.02, 0], [x - th / 2, D, 0], [x + th / 2, D, 0],
                           [x - th / 2, D, wall_h], [x + th / 2, D, wall_h]]))  # fmt: skip
    hl = min(_u(rng, 0.05, 0.07), 0.215 - D)
    s = np.linspace(0, 1, 10)
    path = np.c_[np.zeros(10), D - 0.01 + s * hl, 0.6 * wall_h + s * hl * 0.25]
    handle = tube(path, rx=0.009, ry=0.007, sections=12)
    m = union(base, back, *sides, handle)
    return m, "hand"


def _scissors(rng, v):
    kind = ["office", "kitchen"][v % 2]
    bl = _u(rng, 0.08, 0.11) if kind == "office" else _u(rng, 0.09, 0.11)
    bw = _u(rng, 0.014, 0.02)
    th = _u(rng, 0.004, 0.006)
    ring_r = _u(rng, 0.012, 0.016)
    ring_t = _u(rng, 0.0032, 0.0045)
    z_p = 2 * ring_r + 0.03  # pivot height
    blades = prism([[-bw / 2, z_p - 0.01], [bw / 2, z_p - 0.01], [bw * 0.15, z_p + bl], [-bw * 0.15, z_p + bl]], th)
    pivot = trimesh.creation.cylinder(radius=0.0055, height=th * 1.6, sections=16)
    pivot.apply_transform(_rot([1, 0, 0], np.pi / 2))
    pivot.apply_translation([0, 0, z_p])
    parts = [blades, pivot]
    for k, sx in enumerate((-1, 1)):
        rr = ring_r * (1.0 if k == 0 else _u(rng, 1.0, 1.35))
        ring = trimesh.creation.torus(rr, ring_t, major_sections=24, minor_sections=10)
        ring.apply_transform(_rot([1, 0, 0], np.pi / 2))
        ring.apply_scale([1.0, th / (2 * ring_t) * 1.2, 1.0])
        cx, cz = sx * (rr * 0.9), rr + ring_t
        ring.apply_translation([cx, 0, cz])
        shank = tube(np.array([[cx * 0.5, 0, cz + rr * 0.9], [sx * 0.003, 0, z_p - 0.005]]), rx=ring_t,
                     ry=th / 2, sections=10)  # fmt: skip
        parts += [ring, shank]
    return union(*parts), kind


def _funnel(rng, v):
    kind = ["kitchen", "wide", "long_stem"][v % 3]
    Rm = _u(rng, 0.05, 0.07) if kind != "wide" else _u(rng, 0.07, 0.085)
    hc = _u(rng, 0.045, 0.07)
    rs = _u(rng, 0.006, 0.01)
    ls = _u(rng, 0.03, 0.05) if kind != "long_stem" else _u(rng, 0.06, 0.08)
    wall = 0.0025
    # resting on its wide mouth (stable), stem up; open at both ends
    rim = 0.004
    zs = [0, rim, hc, hc + 0.01, hc + ls]
    rr = [Rm, Rm, rs * 1.6, rs, rs * 0.92]
    z, r = _smooth_profile(zs, rr, 36)
    outer = solid_of_revolution(z, r)
    zi, ri = _offset_inward(z, r, wall)
    zi = np.concatenate([[-0.01], zi[1:-1], [z[-1] + 0.01]])
    ri = np.concatenate([[ri[1]], ri[1:-1], [ri[-2]]])
    cavity = solid_of_revolution(zi, np.maximum(ri, 0.002))
    lip = trimesh.creation.torus(Rm - wall / 2, wall * 1.2, major_sections=SECTIONS, minor_sections=8)
    lip.apply_translation([0, 0, wall * 1.2])
    mesh = difference(union(outer, lip), cavity)
    mesh.apply_translation([0, 0, -mesh.bounds[0, 2]])
    return mesh, kind


def _jug(rng, v):
    kind = ["milk", "pitcher", "cream", "bulb"][v % 4]
    R = _u(rng, 0.04, 0.055)
    H = {"milk": _u(rng, 0.14, 0.19), "pitcher": _u(rng, 0.15, 0.2), "cream": _u(rng, 0.08, 0.11),
         "bulb": _u(rng, 0.12, 0.16)}[kind]  # fmt: skip
    if kind == "pitcher":
        zs, rs = [0, 0.005, H], [0.9 * R, R, 0.85 * R]
    elif kind == "bulb":
        zs, rs = [0, 0.005, 0.35 * H, 0.75 * H, H], [0.8 * R, 0.85 * R, R, 0.6 * R, 0.7 * R]
    else:
        zs, rs = [0, 0.005, 0.4 * H, 0.8 * H, H], [0.85 * R, 0.9 * R, R, 0.82 * R, 0.9 * R]
    z, r = _smooth_profile(zs, rs, 36)
    outer, cavity = vessel(z, r, 0.003, 0.005)
    x0 = float(np.interp(0.6 * H, z, r))
    h = _side_handle(rng, ["D", "C"][v % 2], x0, 0.9 * H, 0.35 * H, _u(rng, 0.025, 0.035), _u(rng, 0.006, 0.009),
                     _u(rng, 0.5, 0.8))  # fmt: skip
    mesh = difference(union(outer, h), cavity)
    return _pour_lip(mesh, H, _u(rng, 0.008, 0.014), direction=np.pi), kind


RECIPES: dict[str, Callable[[np.random.Generator, int], tuple[trimesh.Trimesh, str]]] = {
    "bottle": _bottle, "bowl": _bowl, "can": _can, "box": _box, "cup": _cup, "mug": _mug, "pan": _pan,
    "shaker": _shaker, "plate": _plate, "fork": _fork, "spoon": _spoon, "spatula": _spatula, "knife": _knife,
    "teapot": _teapot, "teacup": _teacup, "ball": _ball, "dustpan": _dustpan, "scissors": _scissors,
    "funnel": _funnel, "jug": _jug,
}  # fmt: skip
assert set(RECIPES) == set(CLASSES) == set(WEIGHT_RANGES_G) == set(THESIS_COUNTS)


# ----------------------------------------------------------------------------------------------
# Validation and placement in the object frame
# ----------------------------------------------------------------------------------------------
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


def generate(class_name: str, index: int, seed: int, max_extent: float = 0.225, attempts: int = 5):
    """One procedural object: (mesh in the object frame, variant). Deterministic in (class, index, seed).

    Variant templates cycle with `index` (every template appears), continuous parameters come from the seed.
    A recipe whose boolean result is not a valid solid is retried with the next sub-seed.
    """
    recipe = RECIPES[class_name]
    last: Exception | None = None
    for attempt in range(attempts):
        rng = np.random.default_rng([seed, attempt])
        try:
            mesh, variant = recipe(rng, index)
            mesh = to_object_frame(mesh)
            ext = float(np.max(mesh.extents))
            if ext > max_extent:  # keep the reference size inside the box (rare: long utensils)
                mesh.apply_scale(max_extent / ext * 0.999)
                mesh = to_object_frame(mesh)
            check_mesh(mesh, max_extent)
            if mesh.body_count != 1:
                raise MeshError(f"{mesh.body_count} disconnected bodies")
            return mesh, variant
        except (MeshError, ValueError) as err:
            last = err
    raise MeshError(f"{class_name} #{index}: no valid mesh after {attempts} attempts: {last}")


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
                results: str, seed: int) -> dict[str, Any]:  # fmt: skip
    lo_g, hi_g = WEIGHT_RANGES_G[class_name]
    ext = mesh.extents
    return {
        "object_id": spec_id, "class_name": class_name, "class_index": CLASSES.index(class_name), "split": split,
        "source": source, "variant": variant, "dim_x": float(ext[0]), "dim_y": float(ext[1]),
        "dim_z": float(ext[2]), "volume": float(mesh.volume), "weight_min_g": float(lo_g),
        "weight_max_g": float(hi_g), "placement": placement_rule(class_name),
        "mesh_path": f"{results}/{spec_id}/mesh.obj", "model_path": f"{results}/{spec_id}/model.xml",
        "n_vertices": len(mesh.vertices), "n_faces": len(mesh.faces), "seed": int(seed),
    }  # fmt: skip


def write_if_changed(text: str, path: str | Path) -> bool:
    """Write `text` atomically unless the file already holds exactly it (keeps its mtime: no needless reruns
    of the per-object jobs downstream when the set grows or one object changes). True when written."""
    from pipeline.core.io import atomic_path

    path = Path(path)
    if path.exists() and path.read_text() == text:
        return False
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return True


def mesh_text(mesh: trimesh.Trimesh) -> str:
    """OBJ text of a mesh (vertices in metres, no normals or materials)."""
    return trimesh.exchange.obj.export_obj(mesh, include_normals=False, include_texture=False, write_texture=False)


def write_mesh(mesh: trimesh.Trimesh, path: str | Path) -> Path:
    """Write an OBJ atomically, leaving an identical existing file untouched."""
    write_if_changed(mesh_text(mesh), path)
    return Path(path)


def write_object_info(row: Mapping[str, Any], path: str | Path) -> Path:
    """What `decompose_mesh` needs of the catalogue (the class, for the mass) as JSON beside the mesh."""
    import json

    write_if_changed(json.dumps(dict(row), indent=2, sort_keys=True, default=str) + "\n", path)
    return Path(path)


def load_mesh(path: str | Path) -> trimesh.Trimesh:
    """Read an OBJ/STL as one mesh without trimesh's automatic processing (so problems stay visible)."""
    loaded = trimesh.load(str(path), force="mesh", process=False)
    if isinstance(loaded, trimesh.Scene):  # an empty file gives an empty scene
        geoms = list(loaded.geometry.values())
        loaded = trimesh.util.concatenate(geoms) if geoms else trimesh.Trimesh()
    return loaded


# ----------------------------------------------------------------------------------------------
# External meshes
# ----------------------------------------------------------------------------------------------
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


# ----------------------------------------------------------------------------------------------
# The stage
# ----------------------------------------------------------------------------------------------
@dataclass
class ObjectSet:
    catalog: pd.DataFrame
    rejected: pd.DataFrame
    meshes: dict[str, trimesh.Trimesh] = field(repr=False, default_factory=dict)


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
        for row, mesh, reason in import_external(external["folder"], external["csv"], max_extent):
            if mesh is None:
                rejected.append({"file": str(row.get("file", "")), "class_name": str(row.get("class", "")),
                                 "split": str(row.get("split", "")), "reason": reason})  # fmt: skip
                if log is not None:
                    log.warning("rejected external mesh %s: %s", row.get("file"), reason)
                continue
            oid = row["object_id"]
            rows.append(catalog_row(oid, row["class"].strip(), row["split"].strip(), "external", str(row["file"]),
                                    mesh, results, 0))  # fmt: skip
            meshes[oid] = mesh
    catalog = pd.DataFrame(rows, columns=CATALOG_SCHEMA.names)
    return ObjectSet(catalog, pd.DataFrame(rejected, columns=REJECTED_SCHEMA.names), meshes)


def load_catalog(path: str | Path) -> pd.DataFrame:
    """Read `objects.parquet` (schema `CATALOG_SCHEMA`, docs/objects.md); checks the columns are there."""
    df = read_parquet(path)
    missing = [c for c in CATALOG_SCHEMA.names if c not in df.columns]
    if missing:
        raise ValueError(f"{path}: not an object catalogue, missing columns {missing}")
    return df


# ----------------------------------------------------------------------------------------------
# Pictures and silhouettes
# ----------------------------------------------------------------------------------------------
def view_rotation(azimuth: float, elevation: float) -> np.ndarray:
    """World-to-camera rotation of an orthographic camera looking at the origin from (azimuth, elevation):
    rows are the image right, image up and viewing direction (towards the object)."""
    ca, sa, ce, se = math.cos(azimuth), math.sin(azimuth), math.cos(elevation), math.sin(elevation)
    eye = np.array([ce * ca, ce * sa, se])
    fwd = -eye
    right = np.cross(fwd, [0.0, 0.0, 1.0])
    right = right / (np.linalg.norm(right) + 1e-12) if np.linalg.norm(right) > 1e-9 else np.array([0.0, 1.0, 0.0])
    up = np.cross(right, fwd)
    return np.stack([right, up, fwd])


def silhouettes(mesh: trimesh.Trimesh, azimuth: float, elevation: float, sizes, supersample: int = 4,
                margin: float = 0.08) -> list[np.ndarray]:  # fmt: skip
    """Binary silhouettes (uint8, 0/255) at each of `sizes`, orthographic view, object centred, filling the frame.

    Projecting the triangles that face the camera and filling each one (OpenCV fillConvexPoly) is exact for a
    closed mesh and needs no GL; one polygon per call, since a multi-polygon fill is even-odd and overlapping
    triangles would cancel. Rendered once at `supersample` x the largest size, then area-averaged to each size and
    thresholded at a quarter coverage.
    """
    import cv2

    R = view_rotation(azimuth, elevation)
    v = (mesh.vertices - mesh.bounds.mean(axis=0)) @ R.T
    xy = v[:, :2]
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    centre, span = (lo + hi) / 2, float(np.max(hi - lo)) + 1e-9
    big = int(max(sizes)) * supersample
    px = (xy - centre) * (big * (1 - 2 * margin) / span) + big / 2
    px[:, 1] = big - px[:, 1]  # image rows grow downwards
    facing = mesh.face_normals @ R[2] < 0  # towards the camera (R[2] is the viewing direction)
    tris = np.round(px[mesh.faces[facing]] * 16).astype(np.int32)  # 4 fractional bits (shift=4)
    img = np.zeros((big, big), np.uint8)
    for tri in tris:
        cv2.fillConvexPoly(img, tri, 255, lineType=cv2.LINE_8, shift=4)
    out = []
    for size in sizes:
        small = cv2.resize(img, (size, size), interpolation=cv2.INTER_AREA) if size != big else img
        # a pixel is shape when a quarter of it is covered, so a utensil seen edge-on (3-5 mm thick at ~8 mm
        # pixels) stays a line; an image that would still come out empty keeps every covered pixel
        mask = small >= 64
        if not mask.any():
            mask = small > 0
        out.append(np.where(mask, 255, 0).astype(np.uint8))
    return out


def silhouette(mesh: trimesh.Trimesh, azimuth: float, elevation: float, size: int, **kw) -> np.ndarray:
    """One binary silhouette (see `silhouettes`)."""
    return silhouettes(mesh, azimuth, elevation, [size], **kw)[0]


def silhouette_views(n_azimuth: int, elevations_deg) -> list[tuple[float, float]]:
    """(azimuth, elevation) in radians: n_azimuth evenly spaced turns at each elevation (Section 3.4.3 views)."""
    return [(2 * math.pi * k / n_azimuth, math.radians(e)) for e in elevations_deg for k in range(n_azimuth)]


def silhouette_dataset(catalog: pd.DataFrame, meshes: Mapping[str, trimesh.Trimesh], views, sizes) -> list:
    """The `objects` shape dataset at each of `sizes`: a list of `pipeline.shapes.datasets.Shapes` (table + N x s x s).

    Split follows the object's split (test objects are unseen objects); label = class index; extra columns
    object_id, view_azimuth, view_elevation (radians).
    """
    from pipeline.shapes.datasets import Shapes

    rows, images = [], [[] for _ in sizes]
    for obj in catalog.itertuples():
        mesh = meshes[obj.object_id]
        for az, el in views:
            for k, im in enumerate(silhouettes(mesh, az, el, sizes)):
                images[k].append(im)
            rows.append({"id": len(rows), "split": obj.split, "label": int(obj.class_index),
                         "class_name": obj.class_name, "object_id": obj.object_id,
                         "view_azimuth": float(az), "view_elevation": float(el)})  # fmt: skip
    table = pd.DataFrame(rows, columns=["id", "split", "label", "class_name", "object_id", "view_azimuth",
                                        "view_elevation"])  # fmt: skip
    return [Shapes(table, np.stack(im) if im else np.zeros((0, s, s), np.uint8)) for im, s in zip(images, sizes)]


def _shade(ax, mesh: trimesh.Trimesh, color, elev: float = 20, azim: float = -60) -> None:
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    tris = mesh.vertices[mesh.faces]
    light = np.array([0.4, -0.5, 0.8])
    light /= np.linalg.norm(light)
    shade = 0.35 + 0.65 * np.clip(mesh.face_normals @ light, 0, 1)
    rgb = np.clip(np.asarray(color)[None, :3] * shade[:, None], 0, 1)
    ax.add_collection3d(Poly3DCollection(tris, facecolors=rgb, edgecolors="none", linewidths=0))
    lo, hi = mesh.bounds
    c, s = (lo + hi) / 2, float(np.max(hi - lo)) / 2
    ax.set_xlim(c[0] - s, c[0] + s)
    ax.set_ylim(c[1] - s, c[1] + s)
    ax.set_zlim(c[2] - s, c[2] + s)
    ax.set_box_aspect((1, 1, 1))
    ax.view_init(elev=elev, azim=azim)
    ax.set_axis_off()


def gallery(items: list[tuple[str, trimesh.Trimesh | list[trimesh.Trimesh]]], title: str, cols: int = 5):
    """A grid of shaded meshes (Figure 5.7 style), or of coloured convex parts (Figure 5.10 style)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = max(1, math.ceil(len(items) / cols))
    fig = plt.figure(figsize=(cols * 2.2, rows * 2.3))
    cmap = plt.get_cmap("tab20")
    for k, (label, geom) in enumerate(items):
        ax = fig.add_subplot(rows, cols, k + 1, projection="3d")
        parts = geom if isinstance(geom, list) else [geom]
        whole = trimesh.util.concatenate(parts) if len(parts) > 1 else parts[0]
        for j, part in enumerate(parts):
            color = cmap(j % 20) if len(parts) > 1 else (0.75, 0.72, 0.65)
            _shade(ax, part, color)
        lo, hi = whole.bounds
        c, s = (lo + hi) / 2, float(np.max(hi - lo)) / 2
        ax.set_xlim(c[0] - s, c[0] + s)
        ax.set_ylim(c[1] - s, c[1] + s)
        ax.set_zlim(c[2] - s, c[2] + s)
        ax.set_title(label, fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig
