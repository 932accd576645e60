"""The hand's geometry as GM measures it (thesis Section 5.2): the analytic surfaces of its links, which the contact
models (Eq. 5.3-5.4) measure cloud points' distances and normals against, and a sphere set of every collision geom,
which the collision term of grasp generation's objective (5.2.4, Eq. 5.8) poses by forward kinematics.

Built once from the hand's MuJoCo collision geoms (`pipeline.sim.hand.HandFK`: capsules, boxes, convex meshes) and
shared (`hand_geometry()`); bodies are HandFK's columns, a link's frame is its body frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.sim import hand as H

#: Hand links with a contact model (notes: "one per hand link and the palm"): the palm, the little finger's
#: metacarpal and every phalanx.  The wrist and forearm collide (generation) but are not contact surfaces.
CONTACT_LINKS = (
    "palm",
    "ffproximal",
    "ffmiddle",
    "ffdistal",
    "mfproximal",
    "mfmiddle",
    "mfdistal",
    "rfproximal",
    "rfmiddle",
    "rfdistal",
    "lfmetacarpal",
    "lfproximal",
    "lfmiddle",
    "lfdistal",
    "thproximal",
    "thmiddle",
    "thdistal",
)
#: Bodies swept along the approach for collisions (notes: "sweep only palm, wrist and forearm").
SWEPT_BODIES = ("forearm", "wrist", "palm")


@dataclass
class Primitive:
    """One collision geom in its body's frame: 'capsule' (radius, half length, axis z), 'box' (half sizes) or
    'mesh' (convex: half-spaces A x <= b)."""

    body: int  # column in HandFK's bodies
    kind: str
    pos: np.ndarray
    rot: np.ndarray
    size: np.ndarray
    planes: np.ndarray | None = None  # (F, 4): unit normal, offset (geom frame)
    vertices: np.ndarray | None = None  # (V, 3) geom frame

    def sdf(self, x_body: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Signed distance (negative inside) of body-frame points (n, 3) and the outward surface normal at the
        nearest surface point (body frame)."""
        x = (x_body - self.pos) @ self.rot  # geom frame
        if self.kind == "capsule":
            r, half = self.size[0], self.size[1]
            c = np.zeros_like(x)
            c[:, 2] = np.clip(x[:, 2], -half, half)
            d = x - c
            norm = np.linalg.norm(d, axis=1)
            nrm = np.where(norm[:, None] > 1e-12, d / np.maximum(norm, 1e-12)[:, None], np.array([1.0, 0, 0]))
            dist = norm - r
        elif self.kind == "box":
            h = self.size[:3]
            q = np.abs(x) - h
            outside = np.linalg.norm(np.maximum(q, 0), axis=1)
            inside = np.minimum(q.max(axis=1), 0)
            dist = outside + inside
            clamp = np.clip(x, -h, h)
            d = x - clamp
            nrm = np.zeros_like(x)
            out = outside > 1e-12
            nrm[out] = d[out] / outside[out, None]
            ax = np.argmax(q[~out], axis=1)
            nrm[np.flatnonzero(~out), ax] = np.sign(x[~out][np.arange(len(ax)), ax])
        else:  # convex mesh: max over face planes (exact inside, a lower bound outside)
            val = x @ self.planes[:, :3].T - self.planes[:, 3]
            f = np.argmax(val, axis=1)
            dist = val[np.arange(len(x)), f]
            nrm = self.planes[f, :3]
        return dist, nrm @ self.rot.T

    def spheres(self, tol: float, box_spacing: float = 1.5) -> tuple[np.ndarray, np.ndarray]:
        """Centres (body frame) and radii of spheres whose union approximates the geom: capsules exactly (spheres
        one radius apart), boxes by spheres of the smallest half size `box_spacing` radii apart, convex meshes by
        a greedy cover within `tol`."""
        if self.kind == "capsule":
            r, half = self.size[0], self.size[1]
            n = int(np.ceil(2 * half / max(r, 1e-3))) + 1
            z = np.linspace(-half, half, n)
            c = np.column_stack([np.zeros(n), np.zeros(n), z])
            rad = np.full(n, r)
        elif self.kind == "box":
            h = np.asarray(self.size[:3], float)
            r = h.min()
            axes = []
            for k in range(3):
                span = h[k] - r
                n = int(np.ceil(2 * span / max(box_spacing * r, 1e-3))) + 1 if span > 1e-6 else 1
                axes.append(np.linspace(-span, span, n) if n > 1 else np.zeros(1))
            c = np.stack([a.ravel() for a in np.meshgrid(*axes, indexing="ij")], axis=1)
            rad = np.full(len(c), r)
        else:
            c, rad = _cover_convex(self.vertices, self.planes, tol)
        return c @ self.rot.T + self.pos, rad


def _cover_convex(vertices: np.ndarray, planes: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Greedy sphere cover of a convex solid: inscribed spheres on an interior grid, picked until every surface
    sample (the vertices) lies within `tol` of one."""
    lo, hi = vertices.min(0), vertices.max(0)
    step = tol
    grid = np.stack(
        [a.ravel() for a in np.meshgrid(*[np.arange(lo[k] + step / 2, hi[k], step) for k in range(3)], indexing="ij")],
        1,
    )
    inside = -(grid @ planes[:, :3].T - planes[:, 3]).max(axis=1)
    grid, rad = grid[inside > tol / 2], inside[inside > tol / 2]
    samples = vertices
    covered = np.zeros(len(samples), bool)
    dist = np.linalg.norm(samples[:, None] - grid[None], axis=2) - rad[None]
    ok = dist <= tol
    chosen = []
    while not covered.all() and len(chosen) < 200:
        gain = (ok & ~covered[:, None]).sum(axis=0)
        best = int(np.argmax(gain))
        if gain[best] == 0:
            break
        chosen.append(best)
        covered |= ok[:, best]
    return grid[chosen], rad[chosen]


class HandGeometry:
    """The hand's collision geometry per body (HandFK columns): link surface distances for contact models, and a
    sphere set of every collision geom for the collision term."""

    def __init__(self, fk: H.HandFK | None = None, sphere_tol: float = 0.02, box_spacing: float = 1.5):
        import mujoco
        from scipy.spatial import ConvexHull

        self.fk = fk or H.HandFK()
        m = self.fk.model
        self.prims: list[Primitive] = []
        for gi, g in enumerate(self.fk.geom_ids):
            t = int(m.geom_type[g])
            body, pos, rot, size = (
                int(self.fk.geom_body[gi]),
                self.fk.geom_pos[gi],
                self.fk.geom_rot[gi],
                m.geom_size[g],
            )
            if t == int(mujoco.mjtGeom.mjGEOM_CAPSULE):
                self.prims.append(Primitive(body, "capsule", pos, rot, size.copy()))
            elif t == int(mujoco.mjtGeom.mjGEOM_BOX):
                self.prims.append(Primitive(body, "box", pos, rot, size.copy()))
            elif t == int(mujoco.mjtGeom.mjGEOM_MESH):
                mid = m.geom_dataid[g]
                v = m.mesh_vert[m.mesh_vertadr[mid] : m.mesh_vertadr[mid] + m.mesh_vertnum[mid]].astype(float)
                eq = ConvexHull(v).equations  # n . x + c <= 0 inside
                planes = np.column_stack([eq[:, :3], -eq[:, 3]])
                self.prims.append(Primitive(body, "mesh", pos, rot, size.copy(), planes, v))
            else:
                raise ValueError(f"unsupported collision geom type {t} ({m.geom(int(g)).name})")
        self.link_body = {name: self.fk.index(name) for name in CONTACT_LINKS}
        centres, radii, bodies = [], [], []
        for p in self.prims:
            c, r = p.spheres(sphere_tol, box_spacing)
            centres.append(c)
            radii.append(r)
            bodies.append(np.full(len(r), p.body))
        self.sphere_centre = np.concatenate(centres)  # body frame
        self.sphere_radius = np.concatenate(radii)
        self.sphere_body = np.concatenate(bodies)
        swept = [self.fk.index(b) for b in SWEPT_BODIES]
        self.sphere_swept = np.isin(self.sphere_body, swept)

    def link_sdf(self, link: str, x_body: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Signed distance of body-frame points to a link's collision surface (union of its geoms) and the
        outward normal at the nearest surface point (body frame)."""
        b = self.link_body[link]
        best_d, best_n = None, None
        for p in self.prims:
            if p.body != b:
                continue
            d, n = p.sdf(x_body)
            if best_d is None:
                best_d, best_n = d, n
            else:
                better = d < best_d
                best_d = np.where(better, d, best_d)
                best_n = np.where(better[:, None], n, best_n)
        if best_d is None:
            raise KeyError(f"link {link} has no collision geometry")
        return best_d, best_n


_GEOMETRY: HandGeometry | None = None


def hand_geometry() -> HandGeometry:
    global _GEOMETRY
    if _GEOMETRY is None:
        _GEOMETRY = HandGeometry()
    return _GEOMETRY
