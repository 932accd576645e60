"""Transfer of GM's contact models to a new cloud (thesis Section 5.2.3, Eq. 5.7) and grasp generation (5.2.4,
Eq. 5.8) with the two-stage selection of 5.2.5, batched over all candidates.

Over 500 lines on purpose: Eq. 5.7 and Eq. 5.8 share one batched hot path (the per-link k-d trees of the query
densities are what the objective evaluates at every annealing step); query densities are the seam to split along.

What a stage calls, for a scene's reference cloud (world frame, the table top at z = 0):

    cloud = surface.surface_features(points, eye=eye)
    cand = generate(models, cloud, np.random.default_rng(seed), params=GMParams(), n_select=100)
    table = candidates_table(scene_id, cand)           # CANDIDATE_SCHEMA columns + GM's (GM_CANDIDATE_SCHEMA)

`generate` returns every candidate that survives both prunings (about 1 % of the seeds), ranked by log-likelihood,
with the 10 x 27 waypoints of `pipeline.sim.candidates` and the closing targets; `selection_stage` says which
were chosen by the 5.2.5 selection ("global" or "type"; "" = not chosen, kept for analysis).

Transfer (Eq. 5.7), per (model, link), by the Monte Carlo procedure of spec/grasp-generator-notes.md: pick a cloud
point uniformly; weight every contact kernel of the link by its feature match exp(-|r - r_k|^2 / 2 sigma^2) (a
Gaussian in (k1, k2) with the link's bandwidth, cut off beyond `match_cutoff` bandwidths); if all vanish, another
point (up to 100 times), then the bandwidth doubles (up to 10 times, each costing the link log 4: the normalised
2-D kernel's height); draw a kernel by weight; the query kernel's pose = the point's surface frame x a spin about
the normal (N(0 or pi, s), s = pi exp(-100 ((k1 - k2) / k1)^2), free on flat patches) x the kernel's link pose;
weight = the summed match weight, normalised per (model, link).  Vectorised per link over all its query kernels:
"draw a kernel by weight" is sampling-importance-resampling (`match_proposals` kernels proposed uniformly, one kept
by w_k x match; their mean estimates the summed match weight), and "another point" draws only among the points
whose features lie within the cut-off of the link's feature range (the others' weights all vanish).

Evaluating Q_i (Eq. 5.7) at a link pose: sum of exp(-|p - p_j|^2 / 2 sigma_p^2) exp(kappa (|q . q_j| - 1)) over
kernels within 25 mm and about 58 degrees. That kernel is a Gaussian in the embedding (p / sigma_p, sqrt(kappa) q)
of R^7 (|q - q_j|^2 = 2 - 2 q . q_j), so one k-d tree per link holds every model's kernels (both signs of each
quaternion near the rim of the hemisphere about the link's mean orientation, for the antipodal symmetry, and the
model index as an eighth coordinate far apart), and one query per link serves every candidate: the sum runs over its
`density_neighbours` nearest kernels (the rest lie beyond about three bandwidths and add a few per cent). During
annealing each candidate keeps its `neighbour_list` nearest kernels per link and refreshes them every
`neighbour_refresh` steps (a Verlet list): moves are small, so the sum over the list equals the sum over the tree to
within the kernels that drift in between refreshes. The seeds' look-ups are the first lists of the candidates that
survive the first pruning.

Generation (Eq. 5.8): seeds draw (model, link, link pose ~ Q, configuration ~ C); the wrist pose puts the link on
its pose (link pose x inverse of the link's forward kinematics at those joints).  Objective:
sum_i log Q_i(FK_i) + log C(h) - collision, where a link with nothing within the cut-offs contributes
`missing_contact_log` and Q_i is scaled by its number of kernels (so a pose on one full-weight kernel scores about
0).  Collision: the hand's collision geoms as spheres (`HandGeometry`) against a voxel distance field of the
single-view object (the visible surface and up to `free_space_depth` behind it is solid, the rest free) and the
table plane z = 0, at the grip (every sphere) and at `sweep_fractions` back along the approach (palm, wrist and
forearm, inflated and weighted more further out); each penetration costs weight (exp(100 depth) - 1).  Simulated
annealing: temperature linear 1 -> 0.1 over both phases, Metropolis, perturbations temperature x 2 mm, rotations
(about the palm centre) of concentration 1000 / T^2, finger joints T x bandwidth; the two prunings keep the top
10 % after seeding and after the first phase.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
import pyarrow as pa
from scipy.spatial import cKDTree

from pipeline.core import transforms as T
from pipeline.core.transforms import normalise, quat_rotate, rot_to_quat, rotvec_to_quat
from pipeline.grasping.generative.model import (
    CONTACT_LINKS,
    DEFAULT_PARAMS,
    FINGER_CTRL,
    GRASP_TYPES,
    GMParams,
    GraspModel,
    HandGeometry,
    hand_geometry,
)
from pipeline.grasping.generative.surface import SurfaceCloud
from pipeline.sim import candidates as K
from pipeline.sim import hand as H

MODEL_GAP = 1.0e4  # embedding distance between models in a link's tree (kernels never mix across models)
NW = K.NWAYPOINTS

GM_CANDIDATE_SCHEMA = pa.schema(
    list(K.CANDIDATE_SCHEMA)
    + [
        pa.field("grasp_type_index", pa.int32()),
        pa.field("model_id", pa.string()),
        pa.field("rank", pa.int32()),
        pa.field("ll_contact", pa.float64()),
        pa.field("ll_config", pa.float64()),
        pa.field("ll_collision", pa.float64()),
        pa.field("selection_stage", pa.string()),  # "global" | "type" | "" (5.2.5's two-stage selection)
    ]
)


class Timer:
    """Accumulated wall time per phase (summed over worker threads)."""

    def __init__(self):
        self.s: dict[str, float] = {}
        self._lock = threading.Lock()

    @contextmanager
    def __call__(self, name: str):
        t = time.perf_counter()
        try:
            yield
        finally:
            with self._lock:
                self.s[name] = self.s.get(name, 0.0) + time.perf_counter() - t


# ----------------------------------------------------------------------------------------------
# Transfer: query densities (Eq. 5.7)
# ----------------------------------------------------------------------------------------------
@dataclass
class LinkDensity:
    """One link's query kernels for every model that has a contact model of it, and their k-d tree."""

    link: str
    body: int
    pos: np.ndarray  # (n, 3)
    quat: np.ndarray  # (n, 4)
    weight: np.ndarray  # (n,), sums to 1 per model
    model: np.ndarray  # (n,) model index
    start: np.ndarray  # (M,) first kernel of each model (-1: none)
    stop: np.ndarray  # (M,)
    log_penalty: np.ndarray  # (M,) bandwidth-doubling penalty
    count: np.ndarray  # (M,) kernels per model
    tree: cKDTree | None = None
    ref_conj: np.ndarray | None = None  # conjugate of the reference orientation of the tree's quaternions
    # tree points (both quaternion signs) + one padding row, for gathers
    t_pos: np.ndarray | None = None
    t_quat: np.ndarray | None = None
    t_wscale: np.ndarray | None = None  # weight x kernels of its model


def _spin_sigma(k1: np.ndarray, k2: np.ndarray, params: GMParams) -> np.ndarray:
    """Spin spread per point (notes): pi exp(-100 ((k1 - k2) / k1)^2); infinite (free) on flat patches."""
    big = np.maximum(np.abs(k1), np.abs(k2))
    ratio = (k1 - k2) / np.maximum(big, 1e-9)
    s = np.pi * np.exp(-params.spin_exponent * ratio**2)
    return np.where(big < params.flat_curvature, np.inf, s)


def build_query_densities(
    models: Sequence[GraspModel],
    cloud: SurfaceCloud,
    rng: np.random.Generator,
    params: GMParams = DEFAULT_PARAMS,
    geometry: HandGeometry | None = None,
) -> QueryDensities:
    """Eq. 5.7's query density of every (model, link) pair on `cloud` (module docstring)."""
    geometry = geometry or hand_geometry()
    frames_q = rot_to_quat(cloud.frames)
    spin = _spin_sigma(cloud.k1, cloud.k2, params)
    links = []
    for link in CONTACT_LINKS:
        members = [(m, c) for m, mod in enumerate(models) for c in mod.contacts if c.link == link]
        if members:
            links.append(_link_density(link, geometry.link_body[link], members, len(models), cloud, frames_q, spin,
                                       rng, params))  # fmt: skip
    return QueryDensities(models, links, params)


def _link_density(link, body, members, n_models, cloud, frames_q, spin, rng, params):
    """Query kernels of one link for all models that have it.  The draw of a contact kernel given a cloud point
    (weights w_k exp(-|r - r_k|^2 / 2 sigma^2)) is sampling-importance-resampling: `match_proposals` kernels
    uniformly, one of them kept by w_k x its match; their mean x the kernel count estimates the summed match
    weight."""
    nq, nr = params.query_kernels, params.match_proposals
    feats = cloud.features
    nmem = len(members)
    sizes = np.array([len(c) for _, c in members])
    seg = np.concatenate([[0], np.cumsum(sizes)])
    kf = np.concatenate([c.features for _, c in members])
    kpos = np.concatenate([c.pose_pos for _, c in members])
    kquat = np.concatenate([c.pose_quat for _, c in members])
    kw = np.concatenate([c.weights for _, c in members])
    bw = np.stack([c.bandwidth for _, c in members])
    doublings = np.zeros(nmem, int)
    chosen_pt = np.zeros((nmem, nq), np.int64)
    chosen_k = np.zeros((nmem, nq), np.int64)
    chosen_w = np.zeros((nmem, nq))

    def propose(mem: np.ndarray, pts: np.ndarray):
        """(n,) members and points -> kept kernel (n,) and estimated summed match weight (n,).  Proposals are
        uniform over the member's kernels and carry w_k as an importance weight (the same target, no search)."""
        k = seg[mem, None] + (rng.random((len(mem), nr)) * sizes[mem, None]).astype(np.int64)
        scale = 1.0 / (bw[mem] * 2.0 ** doublings[mem, None])
        z0 = (feats[pts, None, 0] - kf[k, 0]) * scale[:, None, 0]
        z1 = (feats[pts, None, 1] - kf[k, 1]) * scale[:, None, 1]
        d2 = z0 * z0 + z1 * z1
        g = np.where(d2 < params.match_cutoff**2, np.exp(-0.5 * d2), 0.0) * kw[k]
        gs = g.sum(axis=1)
        pick = (np.cumsum(g, axis=1) < rng.random(len(mem))[:, None] * gs[:, None]).sum(axis=1)
        pick = np.minimum(pick, nr - 1)
        return k[np.arange(len(mem)), pick], gs / nr * sizes[mem]

    def candidates(li: int) -> np.ndarray:
        """Cloud points whose features lie within the cut-off of the member's feature range: any other point's
        weights all vanish, so drawing among these is drawing "another point" until one matches."""
        reach = params.match_cutoff * bw[li] * 2.0 ** doublings[li]
        f = kf[seg[li] : seg[li + 1]]
        inside = np.all((feats >= f.min(axis=0) - reach) & (feats <= f.max(axis=0) + reach), axis=1)
        return np.flatnonzero(inside)

    todo = np.arange(nmem)
    while len(todo):
        failed = []
        for li in todo:
            cand = candidates(li)
            if len(cand) == 0:
                failed.append(li)
                continue
            mem = np.full(nq, li)
            pts = cand[rng.integers(len(cand), size=nq)]
            k, w = propose(mem, pts)
            for _ in range(params.match_retries):  # another point where every weight vanished
                bad = np.flatnonzero(w <= 0)
                if not len(bad):
                    break
                pts[bad] = cand[rng.integers(len(cand), size=len(bad))]
                k[bad], w[bad] = propose(mem[bad], pts[bad])
            if (w <= 0).any():
                failed.append(li)
                continue
            chosen_pt[li], chosen_k[li], chosen_w[li] = pts, k, w
        failed = np.array(failed, int)
        todo = failed[doublings[failed] < params.bandwidth_doublings]
        doublings[todo] += 1  # members still failing after that keep zero weight: no query density
    # Poses: point frame x spin about its normal x the kernel's link pose.
    pts, kk = chosen_pt.ravel(), chosen_k.ravel()
    s = spin[pts]
    free = ~np.isfinite(s)
    theta = np.where(rng.random(len(pts)) < 0.5, 0.0, np.pi) + rng.normal(0, 1, len(pts)) * np.where(free, 0, s)
    theta = np.where(free, rng.uniform(0, 2 * np.pi, len(pts)), theta)
    qspin = np.column_stack([np.cos(theta / 2), np.zeros_like(theta), np.zeros_like(theta), np.sin(theta / 2)])
    qframe = T.quat_mul(frames_q[pts], qspin)
    pos = cloud.points[pts] + quat_rotate(qframe, kpos[kk])
    quat = normalise(T.quat_mul(qframe, kquat[kk]))
    w = chosen_w.ravel()
    model_local = np.repeat(np.arange(nmem), nq)
    keep = w > 0
    pos, quat, w, model_local = pos[keep], quat[keep], w[keep], model_local[keep]
    totals = np.bincount(model_local, weights=w, minlength=nmem)
    w = w / totals[model_local]
    gmodel = np.array([m for m, _ in members])[model_local]
    start, stop = np.full(n_models, -1), np.full(n_models, -1)
    count, penalty = np.zeros(n_models, int), np.zeros(n_models)
    for li, (m, _) in enumerate(members):
        idx = np.flatnonzero(model_local == li)
        if len(idx):
            start[m], stop[m], count[m] = idx[0], idx[-1] + 1, len(idx)
            penalty[m] = -np.log(4.0) * doublings[li]
    ld = LinkDensity(link, body, pos, quat, w, gmodel, start, stop, penalty, count)
    _build_tree(ld, params)
    return ld


def _embed(pos, quat, model, params):
    return np.column_stack(
        [pos / params.position_bandwidth, quat * np.sqrt(params.orientation_concentration), model * MODEL_GAP]
    )


#: Kernels whose quaternion (in the link's reference frame, w >= 0) has w below this also enter the tree negated:
#: a query (w >= 0 too) within the 58 degree cut-off of the opposite sign needs both w < 0.484.
ANTIPODAL_W = 0.49


def _build_tree(ld: LinkDensity, params: GMParams) -> None:
    """The link's k-d tree over the embedding of every model's kernels.  Quaternions are expressed relative to
    the kernels' mean orientation (left-multiplying by a fixed rotation keeps every dot product) and put on the
    w >= 0 hemisphere; only kernels near the hemisphere's rim also enter negated (antipodal symmetry)."""
    scatter = np.einsum("ni,nj->ij", ld.quat, ld.quat * ld.weight[:, None])
    ld.ref_conj = T.quat_conj(np.linalg.eigh(scatter)[1][:, -1])
    q = _canonical(ld.ref_conj, ld.quat)
    dup = np.flatnonzero(q[:, 0] < ANTIPODAL_W)
    src = np.concatenate([np.arange(len(q)), dup])
    quat = np.concatenate([q, -q[dup]])
    pos, model = ld.pos[src], ld.model[src]
    ld.tree = cKDTree(_embed(pos, quat, model, params), balanced_tree=False, compact_nodes=False)
    wscale = (ld.weight * ld.count[ld.model])[src]
    ld.t_pos = np.vstack([pos, np.full((1, 3), 1e6)])
    ld.t_quat = np.vstack([quat, np.array([[1.0, 0, 0, 0]])])
    ld.t_wscale = np.concatenate([wscale, [0.0]])


def _canonical(ref_conj: np.ndarray, quat: np.ndarray) -> np.ndarray:
    q = T.quat_mul(ref_conj, quat)
    return np.where(q[..., :1] < 0, -q, q)


class QueryDensities:
    """Every (model, link) query density on one cloud; evaluation at link poses (Eq. 5.7)."""

    def __init__(self, models: Sequence[GraspModel], links: list[LinkDensity], params: GMParams):
        self.models = list(models)
        self.links = links
        self.params = params
        self.has = np.zeros((len(models), len(links)), bool)
        for li, ld in enumerate(links):
            self.has[:, li] = ld.count > 0
        p = params
        self.d_max = float(
            np.sqrt(
                (p.position_cutoff / p.position_bandwidth) ** 2
                + 2 * p.orientation_concentration * (1 - np.cos(np.deg2rad(p.orientation_cutoff_deg) / 2))
            )
        )
        self.cos_cut = float(np.cos(np.deg2rad(p.orientation_cutoff_deg) / 2))
        self.d_bound = min(self.d_max, p.density_bound)
        self.workers = 1

    def neighbours(self, li: int, model: np.ndarray, pos: np.ndarray, quat: np.ndarray, k: int) -> np.ndarray:
        """(n, k) indices of the nearest tree points of link `li` for the candidates' models (padding = n_tree)."""
        ld = self.links[li]
        x = _embed(pos, _canonical(ld.ref_conj, quat), model, self.params)
        _, idx = ld.tree.query(x, k=k, distance_upper_bound=self.d_bound, workers=self.workers)
        return idx.reshape(len(pos), k)

    def density(self, li: int, idx: np.ndarray, pos: np.ndarray, quat: np.ndarray) -> np.ndarray:
        """Q_i x (kernels of the model) at the poses, summed over the listed kernels, with the hard cut-offs."""
        ld, p = self.links[li], self.params
        dp = pos[:, None] - ld.t_pos[idx]
        d2 = np.sum(dp * dp, axis=2)
        dot = np.sum(_canonical(ld.ref_conj, quat)[:, None] * ld.t_quat[idx], axis=2)
        ok = (d2 < p.position_cutoff**2) & (dot > self.cos_cut)
        e = -0.5 * d2 / p.position_bandwidth**2 + p.orientation_concentration * (dot - 1.0)
        return np.sum(np.where(ok, ld.t_wscale[idx] * np.exp(np.minimum(e, 0.0)), 0.0), axis=1)

    def sample(self, li: int, model: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """Link poses drawn from each model's Q_i: a kernel by weight, then its position and orientation noise."""
        ld, p = self.links[li], self.params
        cum = np.cumsum(ld.weight)
        lo = np.where(ld.start[model] > 0, cum[np.maximum(ld.start[model] - 1, 0)], 0.0)
        lo = np.where(ld.start[model] > 0, lo, 0.0)
        target = lo + rng.random(len(model)) * (cum[ld.stop[model] - 1] - lo)
        k = np.clip(np.searchsorted(cum, target), ld.start[model], ld.stop[model] - 1)
        pos = ld.pos[k] + rng.normal(0, p.position_bandwidth, (len(k), 3))
        dq = rotvec_to_quat(rng.normal(0, 2 / np.sqrt(p.orientation_concentration), (len(k), 3)))
        return pos, normalise(T.quat_mul(ld.quat[k], dq))


# ----------------------------------------------------------------------------------------------
# Collision field
# ----------------------------------------------------------------------------------------------
class CollisionField:
    """Signed distance (voxel grid, negative inside) to the object as a single view shows it: the visible surface
    and up to `free_space_depth` behind it is solid, the rest (its unseen back) free space (notes)."""

    far = 1.0  # signed distance outside the grid (free)

    def __init__(self, cloud: SurfaceCloud, params: GMParams = DEFAULT_PARAMS):
        pts, nrm = cloud.points, cloud.normals
        v = params.collision_voxel
        self.voxel = v
        if len(pts) == 0:
            pts, nrm = np.full((1, 3), 1e3), np.array([[0, 0, 1.0]])  # nothing seen: everything free
        self.lo = pts.min(axis=0) - params.collision_margin
        hi = pts.max(axis=0) + params.collision_margin
        self.shape = np.ceil((hi - self.lo) / v).astype(int) + 1
        axes = [self.lo[k] + v * np.arange(self.shape[k]) for k in range(3)]
        x = np.stack([a.ravel() for a in np.meshgrid(*axes, indexing="ij")], axis=1)
        bound = params.collision_margin
        dist, j = cKDTree(pts).query(x, distance_upper_bound=bound, workers=-1)
        far = ~np.isfinite(dist)
        j = np.where(far, 0, j)
        rel = x - pts[j]
        s = np.sum(rel * nrm[j], axis=1)  # > 0 in front of the surface
        lateral = np.sqrt(np.maximum(np.sum(rel * rel, axis=1) - s * s, 0.0))
        under = (s < 0) & (lateral < params.surface_lateral)
        depth = -s
        sdf = np.where(
            under & (depth <= params.free_space_depth), -depth, np.where(under, depth - params.free_space_depth, dist)
        )
        sdf = np.where(far, bound, sdf)  # no cloud point within the bound: at least that far
        # One border cell of `far` on every side: clipped look-ups outside the grid land there.
        grid = np.full(tuple(self.shape + 2), self.far, np.float32)
        grid[1:-1, 1:-1, 1:-1] = sdf.reshape(tuple(self.shape))
        self.grid = grid
        self._flat = grid.reshape(-1)
        self._origin = self.lo - 1.5 * v  # floor((x - origin) / v) = nearest voxel + 1 (the border)
        self._top = (self.shape + 1).astype(float)
        self._stride = np.array([grid.shape[1] * grid.shape[2], grid.shape[2], 1], np.int64)

    def sdf(self, x: np.ndarray) -> np.ndarray:
        """Nearest-voxel signed distance at points (..., 3); outside the grid: far (free)."""
        g = (x - self._origin) * (1.0 / self.voxel)
        np.clip(g, 0.0, self._top, out=g)
        i = g.astype(np.int64)
        return self._flat[i[..., 0] * self._stride[0] + i[..., 1] * self._stride[1] + i[..., 2]]


# ----------------------------------------------------------------------------------------------
# The objective (Eq. 5.8), batched
# ----------------------------------------------------------------------------------------------
class Objective:
    """log Q (every modelled link) + log C + collision for batches of candidates (model, wrist, ctrl)."""

    def __init__(self, models, dens: QueryDensities, cfield: CollisionField, geometry: HandGeometry, params, timer):
        self.models, self.dens, self.field, self.geo, self.p, self.timer = models, dens, cfield, geometry, params, timer
        self.fk = geometry.fk
        self._pool: ThreadPoolExecutor | None = None
        self.link_body = np.array([ld.body for ld in dens.links], int)
        self.n_links = np.maximum(dens.has.sum(axis=1), 1)  # modelled links per model (contact_normalise)
        # Configuration kernels, stacked per model.
        self.cfg_kern = np.stack([m.config.ctrl for m in models])  # (M, Kc, 20)
        self.cfg_logw = np.log(np.stack([m.config.weights for m in models]) + 1e-300)
        # Swept sphere offsets along each model's approach (relative to the grip wrist pose).
        self.sweep_k = []
        for m in models:
            rel_pos, rel_quat = m.approach_relative()
            w = len(rel_pos)
            ks = [int(round((1 - f) * (w - 1))) for f in params.sweep_fractions]
            self.sweep_k.append((rel_pos[ks], rel_quat[ks]))
        self.sweep_pos = np.stack([s[0] for s in self.sweep_k])  # (M, F, 3)
        self.sweep_quat = np.stack([s[1] for s in self.sweep_k])  # (M, F, 4)
        self.sweep_frac = np.asarray(params.sweep_fractions, float)
        self.sweep_rot = T.quat_to_mat(self.sweep_quat)  # (M, F, 3, 3)
        self.swept = np.flatnonzero(geometry.sphere_swept)
        self.sw_radius = geometry.sphere_radius[self.swept]
        body = geometry.sphere_body
        order = np.argsort(body, kind="stable")
        if not np.array_equal(order, np.arange(len(body))):
            raise ValueError("HandGeometry spheres must be grouped by body")
        self.sphere_slices = [(int(b), slice(int(np.searchsorted(body, b)), int(np.searchsorted(body, b, "right"))))
                              for b in np.unique(body)]  # fmt: skip

    def config_ll(self, model, ctrl, near):
        """log C(h) over a window of the model's kernels around index `near` (the kernels lie on a curve)."""
        win = 12
        kc = self.cfg_kern.shape[1]
        lo = np.clip(near - win, 0, max(kc - 2 * win - 1, 0))
        idx = lo[:, None] + np.arange(min(2 * win + 1, kc))[None]
        kern = self.cfg_kern[model[:, None], idx][..., FINGER_CTRL]
        d = (ctrl[:, None, FINGER_CTRL] - kern) / self.p.config_bandwidth
        e = self.cfg_logw[model[:, None], idx] - 0.5 * np.sum(d * d, axis=2)
        top = e.max(axis=1)
        ll = top + np.log(np.sum(np.exp(e - top[:, None]), axis=1))
        return ll, idx[np.arange(len(idx)), np.argmax(e, axis=1)]

    def __call__(self, model, pos, quat, ctrl, near, lists=None, k=None):
        """Parts (n, 3) = (contact, config, collision), the nearest config kernels, the neighbour lists used, and
        whether the hand dips below the table by more than `table_drop`."""
        p, t = self.p, self.timer
        n = len(model)
        with t("fk"):
            joints = H.ctrl_to_joints(ctrl)
            xpos, xmat = self.fk(pos, quat, joints)
        with t("density"):
            contact = np.zeros(n)
            new_lists = [] if lists is None else lists
            for li in range(len(self.dens.links)):
                ld = self.dens.links[li]
                sel = np.flatnonzero(self.dens.has[model, li])
                b = self.link_body[li]
                lp, lq = xpos[sel, b], rot_to_quat(xmat[sel, b])
                if lists is None:
                    kk = k or p.density_neighbours
                    idx = np.full((n, kk), ld.tree.n, np.int32)  # padding for candidates without this link
                    if len(sel):
                        idx[sel] = self.dens.neighbours(li, model[sel], lp, lq, kk)
                    new_lists.append(idx)
                    idx = idx[sel]
                else:
                    idx = lists[li][sel]
                q = self.dens.density(li, idx, lp, lq)
                ll = np.where(q > np.exp(p.missing_contact_log), np.log(np.maximum(q, 1e-300)), p.missing_contact_log)
                contact[sel] += ll + ld.log_penalty[model[sel]]
            if p.contact_normalise == "mean":
                contact = contact / self.n_links[model]
            elif p.contact_normalise == "gain":  # each modelled link's gain over a missing contact
                contact = contact - self.n_links[model] * p.missing_contact_log
        with t("config"):
            config, near = self.config_ll(model, ctrl, near)
        with t("collision"):
            cost, low = self.collision(model, pos, quat, xpos, xmat)
        return np.column_stack([contact, config, -cost]), near, new_lists, low < -p.table_drop

    def batch(self, model, pos, quat, ctrl, near, lists=None, k=None, chunk: int = 4096):
        """`__call__` over memory-bounded chunks, on `params.threads` threads (numpy and the k-d tree release the
        GIL); the same result whatever the thread count."""
        n = len(model)
        pieces = max(int(np.ceil(n / chunk)), min(self.p.threads, n), 1)
        bounds = np.linspace(0, n, pieces + 1).astype(int)
        sls = [slice(a, b) for a, b in zip(bounds[:-1], bounds[1:])]

        def run(sl):
            ls = None if lists is None else [x[sl] for x in lists]
            return self(model[sl], pos[sl], quat[sl], ctrl[sl], near[sl], ls, k)

        if self.p.threads > 1 and len(sls) > 1:
            if self._pool is None:
                self._pool = ThreadPoolExecutor(self.p.threads)
            out = list(self._pool.map(run, sls))
        else:
            out = [run(sl) for sl in sls]
        parts = np.concatenate([o[0] for o in out])
        near_ = np.concatenate([o[1] for o in out])
        low = np.concatenate([o[3] for o in out])
        if lists is None:
            lists = [np.concatenate([o[2][li] for o in out]) for li in range(len(self.dens.links))]
        return parts, near_, lists, low

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None

    def collision(self, model, pos, quat, xpos, xmat):
        p, geo = self.p, self.geo
        n = len(model)
        c = np.empty((n, len(geo.sphere_radius), 3))
        for b, sl in self.sphere_slices:  # sphere centres, world: per body one batched product
            c[:, sl] = xpos[:, b, None] + np.matmul(geo.sphere_centre[None, sl], xmat[:, b].transpose(0, 2, 1))
        r = geo.sphere_radius
        pen = np.clip(r - self.field.sdf(c), 0.0, 0.2)
        cost = p.collision_weight * np.sum(np.expm1(p.collision_exponent * pen), axis=1)
        pen = np.clip(r - c[..., 2], 0.0, 0.2)
        cost += p.table_weight * np.sum(np.expm1(p.collision_exponent * pen), axis=1)
        low = np.min(c[..., 2] - r, axis=1)
        # Swept palm, wrist, forearm: their spheres in the wrist frame at the grip, carried along the approach.
        rw = T.quat_to_mat(quat)
        sc = np.matmul(c[:, self.swept] - pos[:, None], rw)  # R^T (x - p)
        for f in range(len(self.sweep_frac)):
            rf = np.matmul(rw, self.sweep_rot[model, f])  # wrist at that approach waypoint
            pf = pos + np.matmul(rw, self.sweep_pos[model, f][..., None])[..., 0]
            x = pf[:, None] + np.matmul(sc, rf.transpose(0, 2, 1))
            rad = self.sw_radius + p.sweep_inflation * self.sweep_frac[f]
            gain = 1 + p.sweep_weight_gain * self.sweep_frac[f]
            pen = np.clip(rad - self.field.sdf(x), 0.0, 0.2)
            cost += gain * p.collision_weight * np.sum(np.expm1(p.collision_exponent * pen), axis=1)
            pen = np.clip(rad - x[..., 2], 0.0, 0.2)
            cost += gain * p.table_weight * np.sum(np.expm1(p.collision_exponent * pen), axis=1)
            low = np.minimum(low, np.min(x[..., 2] - rad, axis=1))
        return cost, low


# ----------------------------------------------------------------------------------------------
# Generation
# ----------------------------------------------------------------------------------------------
@dataclass
class State:
    model: np.ndarray
    pos: np.ndarray
    quat: np.ndarray
    ctrl: np.ndarray
    near: np.ndarray  # nearest configuration kernel
    parts: np.ndarray | None = None
    low: np.ndarray | None = None
    lists: list | None = None

    @property
    def ll(self) -> np.ndarray:
        return self.parts.sum(axis=1)

    def take(self, idx: np.ndarray) -> State:
        """The candidates `idx` (neighbour lists included)."""
        return State(
            self.model[idx],
            self.pos[idx],
            self.quat[idx],
            self.ctrl[idx],
            self.near[idx],
            None if self.parts is None else self.parts[idx],
            None if self.low is None else self.low[idx],
            None if self.lists is None else [x[idx] for x in self.lists],
        )


def _chunks(n: int, size: int):
    for lo in range(0, n, size):
        yield slice(lo, min(lo + size, n))


def _evaluate(obj: Objective, s: State, lists: bool, k: int | None = None) -> None:
    """Fill s.parts / s.low / s.near (and the neighbour lists when `lists`) by fresh k-d tree look-ups."""
    s.parts, s.near, ls, s.low = obj.batch(s.model, s.pos, s.quat, s.ctrl, s.near, None, k)
    s.lists = ls if lists else None


def seed(
    models, dens: QueryDensities, geometry: HandGeometry, n: int, rng: np.random.Generator, params: GMParams
) -> State:
    """Seeds (notes): a model, one of its links, a link pose ~ Q, a configuration ~ C; the wrist pose puts the link
    on that pose: T_wrist = T_link x FK_link(h)^-1."""
    n_models = len(models)
    model = np.sort(rng.integers(n_models, size=n))  # grouped by model: k-d tree look-ups run twice as fast
    # one of the model's links, uniformly
    has = dens.has[model]
    nlinks = has.sum(axis=1)
    ok = nlinks > 0
    model, has, nlinks = model[ok], has[ok], nlinks[ok]
    pick = (rng.random(len(model)) * nlinks).astype(int)
    li = np.argmax(np.cumsum(has, axis=1) > pick[:, None], axis=1)
    # configuration ~ C: a kernel by weight, then Gaussian noise on the finger joints
    kc = models[0].config.ctrl.shape[0]
    cw = np.cumsum(np.stack([m.config.weights for m in models]), axis=1)
    cw = (cw / cw[:, -1:] + np.arange(n_models)[:, None]).ravel()  # rows offset by model: one search
    g = np.clip(np.searchsorted(cw, model + rng.random(len(model))) - model * kc, 0, kc - 1)
    ctrl = np.stack([m.config.ctrl for m in models])[model, g].copy()
    ctrl[:, FINGER_CTRL] += rng.normal(0, params.config_bandwidth, (len(model), int(FINGER_CTRL.sum())))
    rng_ = H.ctrl_range()
    ctrl = np.clip(ctrl, rng_[:, 0], rng_[:, 1])
    lpos, lquat = np.empty((len(model), 3)), np.empty((len(model), 4))
    for i in range(len(dens.links)):
        sel = np.flatnonzero(li == i)
        if len(sel):
            lpos[sel], lquat[sel] = dens.sample(i, model[sel], rng)
    # link pose in the wrist frame at those joints, then the wrist pose
    body = np.array([dens.links[i].body for i in range(len(dens.links))])[li]
    fpos, fquat = np.empty((len(model), 3)), np.empty((len(model), 4))
    for sl in _chunks(len(model), 4096):
        xp, xm = geometry.fk(np.zeros((1, 3)), np.array([[1.0, 0, 0, 0]]), H.ctrl_to_joints(ctrl[sl]))
        r = np.arange(sl.stop - sl.start)
        fpos[sl], fquat[sl] = xp[r, body[sl]], rot_to_quat(xm[r, body[sl]])
    quat = normalise(T.quat_mul(lquat, T.quat_conj(fquat)))
    pos = lpos - quat_rotate(quat, fpos)
    return State(model, pos, quat, ctrl, g)


def _anneal(obj: Objective, s: State, temps: np.ndarray, rng: np.random.Generator, params: GMParams, timer) -> None:
    """Simulated annealing (Metropolis) over the temperatures `temps`, in place."""
    palm = H.palm_offset()[0]
    lo_hi = H.ctrl_range()
    nf = int(FINGER_CTRL.sum())
    n = len(s.model)
    for step, temp in enumerate(temps):
        if step % params.neighbour_refresh == 0 and not (step == 0 and s.lists is not None):
            _evaluate(obj, s, lists=True, k=params.neighbour_list)
        with timer("anneal_moves"):
            dq = rotvec_to_quat(rng.normal(0, 2 * temp / np.sqrt(params.step_rotation_concentration), (n, 3)))
            centre = s.pos + quat_rotate(s.quat, palm)
            quat = normalise(T.quat_mul(dq, s.quat))
            pos = centre + quat_rotate(dq, s.pos - centre) + rng.normal(0, params.step_translation * temp, (n, 3))
            ctrl = s.ctrl.copy()
            ctrl[:, FINGER_CTRL] += rng.normal(0, params.step_joints * temp, (n, nf))
            ctrl = np.clip(ctrl, lo_hi[:, 0], lo_hi[:, 1])
        parts, near, _, low = obj.batch(s.model, pos, quat, ctrl, s.near, s.lists)
        with timer("anneal_moves"):
            d = parts.sum(axis=1) - s.ll
            acc = (d >= 0) | (rng.random(n) < np.exp(np.minimum(d, 0) / temp))
            s.pos[acc], s.quat[acc], s.ctrl[acc], s.near[acc] = pos[acc], quat[acc], ctrl[acc], near[acc]
            s.parts[acc], s.low[acc] = parts[acc], low[acc]


def _prune(s: State, fraction: float) -> State:
    """The top `fraction` by log-likelihood, kept grouped by model (the look-ups' locality)."""
    keep = max(1, int(round(len(s.model) * fraction)))
    top = np.argsort(-s.ll, kind="stable")[:keep]
    return s.take(top[np.lexsort((top, s.model[top]))])


def select_two_stage(
    ll: np.ndarray,
    types: np.ndarray,
    n_select: int,
    n_types: int = 10,
    global_fraction: float = 0.5,
    eligible: np.ndarray | None = None,
) -> np.ndarray:
    """5.2.5's two-stage selection: labels per candidate, "global" for the top `global_fraction` of `n_select` by
    log-likelihood regardless of type, "type" for the rest spread evenly over the `n_types` grasp types (the best
    remaining of each type in turn; a type without candidates leaves its share to the others), "" otherwise."""
    ll = np.asarray(ll, float)
    types = np.asarray(types, int)
    elig = np.ones(len(ll), bool) if eligible is None else np.asarray(eligible, bool)
    order = np.flatnonzero(elig)[np.argsort(-ll[elig], kind="stable")]
    out = np.full(len(ll), "", dtype=object)
    n_global = min(int(round(n_select * global_fraction)), len(order))
    out[order[:n_global]] = "global"
    rest = order[n_global:]
    queues = [list(rest[types[rest] == t]) for t in range(n_types)]
    need = min(n_select - n_global, len(rest))
    while need > 0:
        progressed = False
        for q in queues:
            if q and need > 0:
                out[q.pop(0)] = "type"
                need -= 1
                progressed = True
        if not progressed:
            break
    return out.astype(str)


def waypoints_for(models: Sequence[GraspModel], s: State, params: GMParams) -> tuple[np.ndarray, np.ndarray]:
    """(n, 10, 27) waypoints: each model's demonstrated approach moved rigidly onto the new grip, with its finger
    targets along the approach, and (n, 20) closing targets: the candidate's configuration moved `squeeze_rad`
    further along the demonstrated closing direction of each joint the demonstrator flexed.  `grip_waypoint` = "grip" (default) puts the
    configuration itself on the last waypoint (the notes' layout); "approach" keeps the demonstrated pre-grasp
    there, so the hand arrives as the demonstrator's did and the closing phase brings the fingers onto the object."""
    n = len(s.model)
    w = np.empty((n, NW, H.NWAYPOINT))
    close = np.empty((n, H.NCTRL))
    lo_hi = H.ctrl_range()
    for m in np.unique(s.model):
        sel = np.flatnonzero(s.model == m)
        mod = models[m]
        rel_pos, rel_quat = mod.approach_relative()
        ctrl = mod.approach[:, H.CTRL]
        if len(rel_pos) != NW:  # resample the demonstrated approach to 10 waypoints
            src = np.linspace(0, len(rel_pos) - 1, NW)
            i0 = np.minimum(np.floor(src).astype(int), len(rel_pos) - 2)
            a = (src - i0)[:, None]
            rel_pos = (1 - a) * rel_pos[i0] + a * rel_pos[i0 + 1]
            q1 = rel_quat[i0 + 1] * np.sign(np.sum(rel_quat[i0] * rel_quat[i0 + 1], axis=1, keepdims=True))
            rel_quat = normalise((1 - a) * rel_quat[i0] + a * q1)
            ctrl = (1 - a) * ctrl[i0] + a * ctrl[i0 + 1]
        q = s.quat[sel][:, None]
        w[sel, :, H.POS] = s.pos[sel][:, None] + quat_rotate(q, rel_pos[None])
        w[sel, :, H.QUAT] = normalise(T.quat_mul(np.broadcast_to(q, (len(sel), NW, 4)), rel_quat[None]))
        w[sel, :, H.CTRL] = ctrl[None]
        if params.grip_waypoint == "grip":
            w[sel, -1, H.CTRL] = s.ctrl[sel]
        # Each joint the demonstrator flexed moves `squeeze_rad` further in its closing direction: the position
        # servos then press with their capped force wherever the fingers meet the new object (section 5.3.3's
        # extra closing waypoint; the demonstration's own servo error would squeeze a new object barely at all).
        travel = mod.close_ctrl - mod.approach[0, H.CTRL]
        direction = np.where(np.abs(travel) > params.squeeze_min_travel, np.sign(travel), 0.0)
        close[sel] = np.clip(s.ctrl[sel] + params.squeeze_rad * direction[None], lo_hi[:, 0], lo_hi[:, 1])
    return w, close


@dataclass
class Generated:
    """Ranked candidates (rank 0 = most likely) and what produced them."""

    waypoints: np.ndarray  # (n, 10, 27)
    close_ctrl: np.ndarray  # (n, 20)
    grasp_type: np.ndarray  # (n,) str
    grasp_type_index: np.ndarray  # (n,) int
    model_id: np.ndarray  # (n,) str
    rank: np.ndarray  # (n,)
    log_likelihood: np.ndarray
    ll_contact: np.ndarray
    ll_config: np.ndarray
    ll_collision: np.ndarray
    selection_stage: np.ndarray  # (n,) "global" | "type" | ""
    below_table: np.ndarray  # (n,) dropped from the selection: the hand dips below the table
    timings: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.rank)

    def as_dict(self) -> dict[str, np.ndarray]:
        return {k: getattr(self, k) for k in self.__dataclass_fields__ if k != "timings"}


def generate(
    models: Sequence[GraspModel],
    cloud: SurfaceCloud,
    rng: np.random.Generator,
    params: GMParams = DEFAULT_PARAMS,
    n_select: int | None = None,
    geometry: HandGeometry | None = None,
) -> Generated:
    """Ranked GM candidates for one cloud (module docstring).  `n_select` candidates get a 5.2.5 selection stage
    (default: all survivors, half of them "global")."""
    if not models:
        raise ValueError("GM generation needs at least one model")
    geometry = geometry or hand_geometry()
    timer = Timer()
    t0 = time.perf_counter()
    with timer("query_density"):
        dens = build_query_densities(models, cloud, rng, params, geometry)
    with timer("collision_field"):
        field_ = CollisionField(cloud, params)
    obj = Objective(models, dens, field_, geometry, params, timer)
    with timer("seeding"):
        s = seed(models, dens, geometry, params.n_seeds, rng, params)
    inner = Timer()
    obj.timer = inner
    _evaluate(obj, s, lists=params.neighbour_list == params.density_neighbours)  # lists reused by phase 1
    timer.s["seed_evaluation"] = sum(inner.s.values())
    for k_, v in inner.s.items():
        timer.s["seed_" + k_] = v
    a1, a2 = params.anneal_steps
    temps = np.linspace(params.temperature[0], params.temperature[1], max(a1 + a2, 1))
    s = _prune(s, params.prune_fraction)
    anneal = Timer()
    obj.timer = anneal
    _anneal(obj, s, temps[:a1], rng, params, anneal)
    s = _prune(s, params.prune_fraction)
    _anneal(obj, s, temps[a1 : a1 + a2], rng, params, anneal)
    obj.close()
    for k_, v in anneal.s.items():
        timer.s["anneal_" + k_] = v
    with timer("selection"):
        order = np.argsort(-s.ll, kind="stable")
        s = s.take(order)
        w, close = waypoints_for(models, s, params)
        types = np.array([models[m].grasp_type_index for m in s.model])
        stage = select_two_stage(
            s.ll, types, n_select or len(s.model), params.n_types, params.global_fraction, eligible=~s.low
        )
    timer.s["total"] = time.perf_counter() - t0
    return Generated(
        waypoints=w,
        close_ctrl=close,
        grasp_type=np.array([models[m].grasp_type for m in s.model]),
        grasp_type_index=types.astype(np.int32),
        model_id=np.array([models[m].model_id for m in s.model]),
        rank=np.arange(len(s.model), dtype=np.int32),
        log_likelihood=s.ll,
        ll_contact=s.parts[:, 0],
        ll_config=s.parts[:, 1],
        ll_collision=s.parts[:, 2],
        selection_stage=stage,
        below_table=s.low,
        timings=timer.s,
    )


def candidates_table(scene_id: str, g: Generated, view: np.ndarray | None = None, selected_only: bool = False):
    """A GM_CANDIDATE_SCHEMA table (the random source's columns + GM's) of generated candidates."""
    keep = np.flatnonzero(g.selection_stage != "") if selected_only else np.arange(len(g))
    n = len(keep)
    return pd.DataFrame(
        {
            "scene_id": scene_id,
            "candidate_id": np.arange(n, dtype=np.int32),
            "source": "gm",
            "grasp_type": g.grasp_type[keep],
            "view": np.zeros(n, np.int32) if view is None else np.asarray(view, np.int32)[keep],
            "waypoints": list(g.waypoints[keep].reshape(n, -1)),
            "close_ctrl": list(g.close_ctrl[keep]),
            "log_likelihood": g.log_likelihood[keep],
            "grasp_type_index": g.grasp_type_index[keep],
            "model_id": g.model_id[keep],
            "rank": g.rank[keep],
            "ll_contact": g.ll_contact[keep],
            "ll_config": g.ll_config[keep],
            "ll_collision": g.ll_collision[keep],
            "selection_stage": g.selection_stage[keep],
        }
    )


__all__ = [
    "GM_CANDIDATE_SCHEMA",
    "GRASP_TYPES",
    "CollisionField",
    "Generated",
    "QueryDensities",
    "build_query_densities",
    "candidates_table",
    "generate",
    "select_two_stage",
]
