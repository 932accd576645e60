"""Surface features of a point cloud for the generative grasp model (thesis Section 5.2.1, Eq. 5.1-5.2).

Each point x_j = (p_j, q_j, r_j) of the object model O (Eq. 5.1) carries a position, a surface frame q_j and the
descriptor r_j = (k1, k2), the two principal curvatures with k1 >= k2 (spec/grasp-generator-notes.md, "Surface
features").  Here, per point and over the neighbours within `radius` (15 mm, the notes):

- the normal: PCA of the neighbourhood (eigenvector of the smallest eigenvalue of its covariance), oriented towards
  the sensor position `eye` (or, without one, to agree with given normals);
- the principal curvatures and the first principal direction: a least-squares quadric
  w = a u^2 + b uv + c v^2 + d u + e v + f fitted in the PCA frame (u, v tangent, w along the normal), whose shape
  operator S = I^-1 II at the origin (first and second fundamental forms of the graph surface) gives them as its
  eigenvalues and eigenvectors.  Sign convention: convex is positive (a sphere of radius R seen from outside has
  k1 = k2 = 1/R, a cylinder k1 = 1/R around the circumference and k2 = 0 along its axis, a plane 0 and 0);
- the surface frame: z = normal, x = first principal direction re-orthogonalised against z, y = z x x.

Everything is batched: one k-d tree query finds every neighbourhood (padded to `max_neighbours`), the
covariances and the quadric's normal equations are stacked matrix products, and the 3 x 3
eigenproblems and 6 x 6 solves run as stacked numpy calls, so a 20,000-point cloud takes about a second.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

#: Neighbourhood radius for normals and curvatures (the notes: 15 mm).
FEATURE_RADIUS = 0.015


@dataclass
class SurfaceCloud:
    """A point cloud with its surface features (Eq. 5.1's x_j = (p_j, q_j, r_j)), all in one (world) frame."""

    points: np.ndarray  # (N, 3) m
    normals: np.ndarray  # (N, 3) unit, towards the sensor
    k1: np.ndarray  # (N,) first principal curvature, 1/m (k1 >= k2; convex positive)
    k2: np.ndarray  # (N,) second principal curvature, 1/m
    dir1: np.ndarray  # (N, 3) unit first principal direction, orthogonal to the normal
    eye: np.ndarray | None = None  # (3,) sensor position, when known

    def __len__(self) -> int:
        return len(self.points)

    @property
    def features(self) -> np.ndarray:
        """(N, 2) descriptors r_j = (k1, k2)."""
        return np.column_stack([self.k1, self.k2])

    @property
    def frames(self) -> np.ndarray:
        """(N, 3, 3) surface frames (columns x = principal direction, y = z x x, z = normal)."""
        return surface_frames(self.normals, self.dir1)


def surface_frames(normals: np.ndarray, dir1: np.ndarray) -> np.ndarray:
    """Rotation matrices with z = normal and x = `dir1` re-orthogonalised against z (Gram-Schmidt)."""
    z = np.asarray(normals, float)
    z = z / np.linalg.norm(z, axis=-1, keepdims=True)
    x = np.asarray(dir1, float) - np.sum(dir1 * z, axis=-1, keepdims=True) * z
    bad = np.linalg.norm(x, axis=-1) < 1e-9
    if bad.any():  # direction parallel to the normal: any tangent will do
        alt = np.where(np.abs(z[bad, :1]) < 0.9, np.array([1.0, 0, 0]), np.array([0, 1.0, 0]))
        x[bad] = alt - np.sum(alt * z[bad], axis=-1, keepdims=True) * z[bad]
    x = x / np.linalg.norm(x, axis=-1, keepdims=True)
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=-1)


def support_subset(points: np.ndarray, spacing: float) -> np.ndarray:
    """Indices of one point per cubic voxel of side `spacing` (the first in cloud order): a density cap."""
    keys = np.floor(np.asarray(points) / spacing).astype(np.int64)
    _, first = np.unique(keys, axis=0, return_index=True)
    return np.sort(first)


def surface_features(
    points: np.ndarray,
    eye: np.ndarray | None = None,
    normals: np.ndarray | None = None,
    radius: float = FEATURE_RADIUS,
    min_neighbours: int = 8,
    max_neighbours: int = 128,
    chunk: int = 4096,
) -> SurfaceCloud:
    """Normals, principal curvatures and principal directions of every point (module docstring).

    Orientation: towards `eye` when given, else to agree with `normals` (e.g. a stored cloud's), else +z.
    Neighbours come from a support subset of at most one point per voxel of side r sqrt(pi / max_neighbours)
    (2.3 mm for 15 mm and 128), so a full 15 mm disc holds about `max_neighbours` of them however dense the cloud
    (the nearest `max_neighbours` within `radius` are used).  Points with fewer than `min_neighbours` neighbours
    get curvature 0 and an arbitrary tangent direction.
    """
    p = np.asarray(points, float)
    n = len(p)
    nrm, dir1 = np.zeros((n, 3)), np.zeros((n, 3))
    k1, k2 = np.zeros(n), np.zeros(n)
    if n == 0:
        return SurfaceCloud(p.reshape(0, 3), nrm, k1, k2, dir1, eye)
    spacing = radius * np.sqrt(np.pi / max_neighbours)
    sup = p[support_subset(p, spacing)]
    kk = min(max_neighbours, len(sup))
    _, idx = cKDTree(sup).query(p, k=kk, distance_upper_bound=radius, workers=-1)
    idx = idx.reshape(n, kk)
    sup = np.vstack([sup, np.zeros((1, 3))])  # row len(sup): the "missing" index of the query
    if eye is not None:
        ref = np.asarray(eye, float)[None] - p
    elif normals is not None:
        ref = np.asarray(normals, float)
    else:
        ref = np.broadcast_to(np.array([0, 0, 1.0]), p.shape)
    count = np.zeros(n)
    for lo in range(0, n, chunk):
        hi = min(lo + chunk, n)
        sl = slice(lo, hi)
        valid = idx[sl] < len(sup) - 1
        cnt = valid.sum(axis=1).astype(float)
        count[sl] = cnt
        q = sup[idx[sl]]
        vm = valid[..., None]
        # Normals: PCA of the neighbourhood.
        mean = np.sum(q * vm, axis=1) / np.maximum(cnt, 1)[:, None]
        d = (q - mean[:, None]) * vm
        cov = np.matmul(d.transpose(0, 2, 1), d)
        _, vecs = np.linalg.eigh(cov)
        nz, e1 = vecs[:, :, 0], vecs[:, :, 2]
        nz[np.sum(nz * ref[sl], axis=1) < 0] *= -1
        e2 = np.cross(nz, e1)  # right-handed (e1, e2, n)
        # Quadric w = a u^2 + b uv + c v^2 + d u + e v + f in the PCA frame, by least squares (unit-free columns).
        rel = (q - p[sl, None]) / radius
        u = np.einsum("nkj,nj->nk", rel, e1)
        v = np.einsum("nkj,nj->nk", rel, e2)
        w = np.einsum("nkj,nj->nk", rel, nz)
        phi = np.stack([u * u, u * v, v * v, u, v, np.ones_like(u)], axis=2) * vm
        a_mat = np.matmul(phi.transpose(0, 2, 1), phi) + np.eye(6)[None] * 1e-9
        b_vec = np.matmul(phi.transpose(0, 2, 1), (w * valid)[..., None])
        coef = np.linalg.solve(a_mat, b_vec)[..., 0]
        # Back to metres: w/r = a (u/r)^2 ... -> a_m = a / r, d_m = d.
        fuu, fuv, fvv = 2 * coef[:, 0] / radius, coef[:, 1] / radius, 2 * coef[:, 2] / radius
        fu, fv = coef[:, 3], coef[:, 4]
        c1, c2, dd = _principal(fuu, fuv, fvv, fu, fv)
        t = dd[:, :1] * (e1 + fu[:, None] * nz) + dd[:, 1:] * (e2 + fv[:, None] * nz)
        t -= np.sum(t * nz, axis=1, keepdims=True) * nz
        t /= np.linalg.norm(t, axis=1, keepdims=True)
        nrm[sl], dir1[sl], k1[sl], k2[sl] = nz, t, c1, c2
        few = cnt < min_neighbours
        k1[sl][few], k2[sl][few] = 0.0, 0.0
        dir1[sl][few] = e1[few]
    return SurfaceCloud(p, nrm, k1, k2, dir1, None if eye is None else np.asarray(eye, float))


def _principal(fuu, fuv, fvv, fu, fv):
    """Principal curvatures (k1 >= k2, convex positive) and the k1 direction in (u, v) of a graph surface
    w = f(u, v) at the origin: eigen-decomposition of -S, S = I^-1 II (first and second fundamental forms)."""
    g = np.sqrt(1 + fu * fu + fv * fv)
    e_, f_, g_ = 1 + fu * fu, fu * fv, 1 + fv * fv
    l_, m_, n_ = -fuu / g, -fuv / g, -fvv / g  # minus: bending away from the normal (convex) is positive
    det = e_ * g_ - f_ * f_
    s11 = (g_ * l_ - f_ * m_) / det
    s12 = (g_ * m_ - f_ * n_) / det
    s21 = (e_ * m_ - f_ * l_) / det
    s22 = (e_ * n_ - f_ * m_) / det
    half_tr = (s11 + s22) / 2
    disc = np.sqrt(np.maximum(half_tr**2 - (s11 * s22 - s12 * s21), 0.0))
    k1, k2 = half_tr + disc, half_tr - disc
    # Eigenvector of k1: (s12, k1 - s11) or (k1 - s22, s21), whichever is better conditioned.
    va = np.stack([s12, k1 - s11], axis=1)
    vb = np.stack([k1 - s22, s21], axis=1)
    vec = np.where((np.sum(va * va, 1) >= np.sum(vb * vb, 1))[:, None], va, vb)
    vec[np.sum(vec * vec, axis=1) < 1e-18] = [1.0, 0.0]  # umbilic: any direction
    return k1, k2, vec
