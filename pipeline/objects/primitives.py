"""Geometric building blocks of the procedural object set (thesis Section 5.4): solids of revolution and vessels,
tubes swept along curves (handles, spouts), convex hulls (boxes, blades, plates), rims and pouring lips, and the exact
mesh booleans (manifold3d through trimesh) that join them.  Metres; z is up.
"""

from __future__ import annotations

import math

import numpy as np
import trimesh
from scipy.interpolate import PchipInterpolator

SECTIONS = 48  # around a revolved profile: smooth enough for 28-128 px silhouettes, small for CoACD


def smooth_profile(z_ctrl, r_ctrl, n: int = 40) -> tuple[np.ndarray, np.ndarray]:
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
    return clean(mesh)


def offset_inward(z: np.ndarray, r: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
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
    zi, ri = offset_inward(z, r, wall)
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
    return clean(trimesh.Trimesh(verts, np.array(faces), process=True))


def hull(points) -> trimesh.Trimesh:
    """Convex hull of points (boxes, blades, plates of utensils)."""
    return trimesh.convex.convex_hull(np.asarray(points, float))


def rounded_box(size, radius: float, n: int = 2) -> trimesh.Trimesh:
    """Box with rounded edges: convex hull of eight spheres."""
    size = np.asarray(size, float)
    radius = float(min(radius, size.min() / 2 - 1e-4))
    sphere = trimesh.creation.icosphere(subdivisions=n, radius=max(radius, 1e-4)).vertices
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * (size / 2 - radius)
    return hull((corners[:, None, :] + sphere[None]).reshape(-1, 3))


def ellipsoid(a: float, b: float, c: float, subdivisions: int = 3) -> trimesh.Trimesh:
    """Ellipsoid with semi-axes a, b, c along x, y, z (a scaled icosphere)."""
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


def clean(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """Merge duplicate vertices, drop degenerate and duplicate faces, fix normals (in place; returns the mesh)."""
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


def lip_ring(major: float, minor: float, z: float, sections: int, minor_sections: int = 8) -> trimesh.Trimesh:
    """A rolled lip: a torus at height `z`, turned half a section about z.

    Why turned: an unturned torus has its vertices on the same meridians as a solid of revolution with the same
    `sections`, so some land exactly on the wall's edges. The boolean keeps them as distinct vertices at identical
    coordinates; a default `trimesh.load` merges them into edges of four faces (not watertight, many pieces).
    """
    ring = trimesh.creation.torus(major, minor, major_sections=sections, minor_sections=minor_sections)
    ring.apply_transform(rotation([0, 0, 1], math.pi / sections))
    ring.apply_translation([0, 0, z])
    return ring


def rotation(axis, angle: float) -> np.ndarray:
    """4 x 4 homogeneous rotation by `angle` about `axis` (trimesh's, for `apply_transform`)."""
    return trimesh.transformations.rotation_matrix(angle, axis)


def handle_path(kind: str, x0: float, z_top: float, z_bot: float, reach: float, n: int = 24) -> np.ndarray:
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
        return resample(pts, n * 2)
    if kind == "ear":
        t = np.linspace(np.pi * 0.6, -np.pi * 0.4, n)
        return np.c_[x_in + (reach + 0.003) * np.cos(t) * 1.0, np.zeros(n), zc + h * np.sin(t)]
    raise ValueError(kind)


def resample(pts: np.ndarray, n: int) -> np.ndarray:
    """Points evenly spaced by arc length along a polyline (drops duplicates that would break a tube)."""
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    s = np.concatenate([[0], np.cumsum(seg)])
    keep = np.concatenate([[True], seg > 1e-9])
    s, pts = s[keep], pts[keep]
    t = np.linspace(0, s[-1], n)
    return np.c_[[np.interp(t, s, pts[:, k]) for k in range(3)]].T


def side_handle(kind, x0, z_top, z_bot, reach, thick, flat) -> trimesh.Trimesh:
    """A side handle (mug, teapot, jug) along `handle_path`: elliptical section, `thick` by `thick * flat`."""
    path = handle_path(kind, x0, z_top, z_bot, reach)
    return tube(path, rx=thick * flat, ry=thick, sections=14)


def pour_lip(mesh: trimesh.Trimesh, H: float, size: float, direction: float = 0.0) -> trimesh.Trimesh:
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


def utensil_handle(L: float, width: float, thick: float, bend: float = 0.0, n: int = 14):
    """A flat utensil handle along z from 0 to L (width along x, thickness along y), slightly bent in y."""
    s = np.linspace(0, 1, n)
    path = np.c_[np.zeros(n), bend * np.sin(np.pi * s), 0.002 + s * (L - 0.002)]
    wid = width * (0.75 + 0.35 * np.sin(np.pi * (0.15 + 0.6 * s)))  # wider near the grip end
    wid[-1] *= 0.6
    # for a path along z the tube's first section axis is x, so rx is the width
    return tube(path, rx=wid / 2, ry=np.full(n, thick / 2), sections=14)
