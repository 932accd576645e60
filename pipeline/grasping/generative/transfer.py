"""Transfer of GM's contact models to a new cloud (thesis Section 5.2.3, Eq. 5.7): the query density of every
(model, link) pair on the cloud, and its evaluation at link poses, which grasp generation
(`pipeline.grasping.generative.generation`, 5.2.4, Eq. 5.8) runs at every annealing step.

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
`density_neighbours` nearest kernels (the rest lie beyond about three bandwidths and add a few per cent).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from pipeline.core import transforms as T
from pipeline.core.transforms import normalise, quat_rotate, rot_to_quat, rotvec_to_quat
from pipeline.grasping.generative import jit_transfer as JX
from pipeline.grasping.generative.hand_geometry import CONTACT_LINKS, HandGeometry, hand_geometry
from pipeline.grasping.generative.model import DEFAULT_PARAMS, GMParams, GraspModel
from pipeline.grasping.generative.surface import SurfaceCloud

MODEL_GAP = 1.0e4  # embedding distance between models in a link's tree (kernels never mix across models)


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
    if params.query_sampler == "compiled":  # one compiled pass, numba's generator seeded from the stream
        # (numba's Mersenne Twister keeps the seed's low 32 bits: still one fixed seed per link and scene)
        chosen_pt, chosen_k, chosen_w, doublings = JX.draw_link(
            int(rng.integers(2**63)), np.ascontiguousarray(feats, float), np.ascontiguousarray(kf, float),
            np.ascontiguousarray(kw, float), seg.astype(np.int64), sizes.astype(np.int64),
            np.ascontiguousarray(bw, float), nq, nr, float(params.match_cutoff), int(params.match_retries),
            int(params.bandwidth_doublings),
        )  # fmt: skip
    elif params.query_sampler == "stream":
        chosen_pt, chosen_k, chosen_w, doublings = _draw_stream(feats, kf, kw, seg, sizes, bw, rng, params)
    else:
        raise ValueError(f"grasping.gm.query_sampler {params.query_sampler!r}: 'compiled' or 'stream'")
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
    lo = np.searchsorted(model_local, np.arange(nmem))  # model_local is sorted: each member's kernels in one run
    hi = np.searchsorted(model_local, np.arange(nmem), side="right")
    has = hi > lo
    m_of = np.array([m for m, _ in members])[has]
    start[m_of], stop[m_of], count[m_of] = lo[has], hi[has], (hi - lo)[has]
    penalty[m_of] = -np.log(4.0) * doublings[has]
    ld = LinkDensity(link, body, pos, quat, w, gmodel, start, stop, penalty, count)
    _build_tree(ld, params)
    return ld


def _draw_stream(feats, kf, kw, seg, sizes, bw, rng, params):
    """`jit_transfer.draw_link`'s procedure as a loop over the members drawing from numpy's stream (the
    "stream" sampler, the reference): the chosen cloud point, contact kernel and estimated summed match weight
    of each query kernel per member (weight 0: the member failed), and the members' bandwidth doublings."""
    nq, nr = params.query_kernels, params.match_proposals
    nmem = len(sizes)
    doublings = np.zeros(nmem, int)
    chosen_pt = np.zeros((nmem, nq), np.int64)
    chosen_k = np.zeros((nmem, nq), np.int64)
    chosen_w = np.zeros((nmem, nq))

    def propose(mem: np.ndarray, pts: np.ndarray):
        """(n,) members and points -> kept kernel (n,) and estimated summed match weight (n,).  Proposals are
        uniform over the member's kernels and carry w_k as an importance weight (the same target, no search)."""
        if params.kernels == "jit":  # the same draws, matched per element (`jit_transfer.match`)
            r1 = rng.random((len(mem), nr))
            r2 = rng.random(len(mem))
            return JX.match(mem, pts, r1, r2, seg, sizes, bw, doublings, feats, kf, kw, params.match_cutoff**2)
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
    return chosen_pt, chosen_k, chosen_w, doublings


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
        # Every link's tree points (with its padding row) in one table, for one gather over all (candidate, link)
        # pairs (`density_pairs`).
        if links:
            sizes = np.array([len(ld.t_pos) for ld in links])
            self.offset = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
            self.all_pos = np.vstack([ld.t_pos for ld in links])
            self.all_quat = np.vstack([ld.t_quat for ld in links])
            self.all_wscale = np.concatenate([ld.t_wscale for ld in links])
            self.ref_conj = np.stack([ld.ref_conj for ld in links])
            self.log_penalty = np.stack([ld.log_penalty for ld in links])  # (L, M)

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

    def gather(self, lists: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """The listed kernels' (position, quaternion, weight x count), (n, L, k, .) per candidate and link: gathered
        once per neighbour-list refresh, read contiguously at every annealing step in between."""
        if not self.links:
            return None
        g = np.stack(lists, axis=1) + self.offset[None, :, None]
        return self.all_pos[g], self.all_quat[g], self.all_wscale[g]

    def density_pairs(self, li, kern, pos, quat) -> np.ndarray:
        """`density` for (candidate, link) pairs of any links at once: link `li[j]` at pose j with its listed
        kernels `kern` (`gather`'s arrays for these pairs); the same values, element by element, as `density`."""
        p = self.params
        k_pos, k_quat, k_w = kern
        dp = pos[:, None] - k_pos
        d2 = np.sum(dp * dp, axis=2)
        dot = np.sum(_canonical(self.ref_conj[li], quat)[:, None] * k_quat, axis=2)
        ok = (d2 < p.position_cutoff**2) & (dot > self.cos_cut)
        e = -0.5 * d2 / p.position_bandwidth**2 + p.orientation_concentration * (dot - 1.0)
        return np.sum(np.where(ok, k_w * np.exp(np.minimum(e, 0.0)), 0.0), axis=1)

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
