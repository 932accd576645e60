"""The objective of GM's grasp generation (thesis Section 5.2.4, Eq. 5.8), batched over candidates, and the collision
field its collision term measures penetrations in.

Objective: sum_i log Q_i(FK_i) + log C(h) - collision, where Q_i is the link's query density (Eq. 5.7,
`pipeline.grasping.generative.transfer`), C the configuration model (Eq. 5.5-5.6), a link with nothing within the
cut-offs contributes `missing_contact_log` and Q_i is scaled by its number of kernels (so a pose on one full-weight
kernel scores about 0).  Collision: the hand's collision geoms as spheres (`HandGeometry`) against a voxel distance
field of the single-view object (the visible surface and up to `free_space_depth` behind it is solid, the rest free)
and the table plane z = 0, at the grip (every sphere) and at `sweep_fractions` back along the approach (palm, wrist
and forearm, inflated and weighted more further out); each penetration costs weight (exp(100 depth) - 1).
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np
from scipy.ndimage import distance_transform_edt
from scipy.spatial import cKDTree

from pipeline.core import transforms as T
from pipeline.core.transforms import rot_to_quat
from pipeline.grasping.generative import jit as JT
from pipeline.grasping.generative.hand_geometry import HandGeometry
from pipeline.grasping.generative.model import DEFAULT_PARAMS, FINGER_CTRL, GMParams
from pipeline.grasping.generative.surface import SurfaceCloud
from pipeline.grasping.generative.transfer import QueryDensities
from pipeline.sim import hand as H

#: `kernels` values: the compiled per-candidate kernels or the numpy reference.
KERNELS = ("jit", "numpy")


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
        # Only voxels that may lie within `bound` of a point are looked up: a voxel's distance to the nearest
        # occupied grid node (exact Euclidean distance transform) minus half a voxel diagonal is a lower bound on
        # its distance to any point, and the others get what the look-up would return (none within the bound).
        node = np.clip(np.rint((pts - self.lo) / v).astype(np.int64), 0, self.shape - 1)
        free = np.ones(tuple(self.shape), bool)
        free[node[:, 0], node[:, 1], node[:, 2]] = False
        lower = distance_transform_edt(free).ravel() * v - v * np.sqrt(3.0) / 2
        near = np.flatnonzero(lower < bound + 1e-9)
        dist, j = np.full(len(x), np.inf), np.zeros(len(x), np.int64)
        dist[near], j[near] = cKDTree(pts).query(x[near], distance_upper_bound=bound, workers=-1)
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
        self.origin, self.top, self.stride = self._origin, self._top, self._stride  # for the compiled look-up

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
        if params.kernels not in KERNELS:
            raise ValueError(f"grasping.gm.kernels {params.kernels!r}: one of {KERNELS}")
        self.models, self.dens, self.field, self.geo, self.p, self.timer = models, dens, cfield, geometry, params, timer
        self.fk = geometry.fk
        self._pool: ThreadPoolExecutor | None = None
        self._bounds: dict[int, np.ndarray] = {}
        self.link_body = np.array([ld.body for ld in dens.links], int)
        self.n_links = np.maximum(dens.has.sum(axis=1), 1)  # modelled links per model (contact_normalise)
        # Configuration kernels, stacked per model.
        self.cfg_kern = np.stack([m.config.ctrl for m in models])  # (M, Kc, 20)
        self.cfg_fingers = np.ascontiguousarray(self.cfg_kern[..., FINGER_CTRL])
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
        self.jit = JT.Kernels(self) if params.kernels == "jit" else None

    def config_ll(self, model, ctrl, near):
        """log C(h) over a window of the model's kernels around index `near` (the kernels lie on a curve)."""
        if self.jit is not None:
            return self.jit.config_ll(model, ctrl, near)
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
        with t("fk"):
            xpos, xmat = self.kinematics(pos, quat, ctrl)
        with t("density"):
            contact, new_lists = self.contact(model, xpos, xmat, lists, k)
        with t("config"):
            config, near = self.config_ll(model, ctrl, near)
        with t("collision"):
            cost, low = self.collision(model, pos, quat, xpos, xmat)
        return np.column_stack([contact, config, -cost]), near, new_lists, low < -p.table_drop

    def kinematics(self, pos, quat, ctrl):
        if self.jit is not None:
            return self.jit.fk(pos, quat, ctrl)
        return self.fk(pos, quat, H.ctrl_to_joints(ctrl))

    def contact(self, model, xpos, xmat, lists=None, k=None, link_body=None, kern=None):
        """sum_i log Q_i over the modelled links (Eq. 5.7) and the neighbour lists it used (fresh ones if none);
        `link_body`: the column of each link's body in xpos / xmat (default: the hand's body index); `kern`: the
        lists' kernels as `QueryDensities.gather` returns them (gathered here if not given)."""
        p, dens = self.p, self.dens
        link_body = self.link_body if link_body is None else link_body
        n, nl = len(model), len(dens.links)
        if nl == 0:
            return self._normalise(np.zeros(n), model), []
        cand, li = np.nonzero(dens.has[model])  # every (candidate, modelled link) pair, by candidate
        b = link_body[li]
        lp, lq = xpos[cand, b], rot_to_quat(xmat[cand, b])
        if lists is None:  # fresh look-ups, one k-d tree query per link
            kk = k or p.density_neighbours
            lists = [np.full((n, kk), ld.tree.n, np.int32) for ld in dens.links]  # padding: no such link
            for j in range(nl):
                sel = np.flatnonzero(li == j)
                if len(sel):
                    lists[j][cand[sel]] = dens.neighbours(j, model[cand[sel]], lp[sel], lq[sel], kk)
        if self.jit is not None and kern is None:  # the compiled term reads the listed rows in place
            return self.jit.contact(model, xpos, xmat, self.jit.rows(lists)), lists
        if kern is None:
            g = np.stack(lists, axis=1)[cand, li] + dens.offset[li][:, None]
            kern = dens.all_pos[g], dens.all_quat[g], dens.all_wscale[g]
        else:
            kern = tuple(x[cand, li] for x in kern)
        q = dens.density_pairs(li, kern, lp, lq)
        ll = np.where(q > np.exp(p.missing_contact_log), np.log(np.maximum(q, 1e-300)), p.missing_contact_log)
        per_link = np.zeros((n, nl))
        per_link[cand, li] = ll + dens.log_penalty[li, model[cand]]
        contact = np.zeros(n)
        for j in range(nl):  # summed in link order (adding the zeros of unmodelled links changes nothing)
            contact += per_link[:, j]
        new_lists = lists
        return self._normalise(contact, model), new_lists

    def gather(self, lists):
        """The listed kernels for the annealing steps between refreshes: `QueryDensities.gather`'s arrays, or for
        the compiled kernels their rows (1-tuple)."""
        if self.jit is not None and self.dens.links:
            return (self.jit.rows(lists),)
        return self.dens.gather(lists)

    def _normalise(self, contact, model):
        p = self.p
        if p.contact_normalise == "mean":
            return contact / self.n_links[model]
        if p.contact_normalise == "gain":  # each modelled link's gain over a missing contact
            return contact - self.n_links[model] * p.missing_contact_log
        return contact

    def contact_bound(self, k: int) -> np.ndarray:
        if k not in self._bounds:
            self._bounds[k] = self._contact_bound(k)
        return self._bounds[k]

    def _contact_bound(self, k: int) -> np.ndarray:
        """(M,) an upper bound on each model's contact term when the sums run over at most `k` kernels per link:
        every kernel adds at most its weight x count (the Gaussian factors are <= 1), so log Q_i <= log of the
        link's `k` largest, floored at the missing-contact log as the objective floors it (Eq. 5.7-5.8)."""
        p = self.p
        raw = np.zeros(len(self.models))
        for ld in self.dens.links:
            for m in np.flatnonzero(ld.count > 0):
                w = np.sort(ld.weight[ld.start[m] : ld.stop[m]] * ld.count[m])[::-1][:k]
                raw[m] += max(np.log(max(w.sum(), 1e-300)), p.missing_contact_log) + ld.log_penalty[m]
        bound = self._normalise(raw, np.arange(len(self.models)))
        return bound + 1e-6 * (1 + np.abs(bound))  # rounding margin

    def batch(self, model, pos, quat, ctrl, near, lists=None, k=None, chunk: int = 4096):
        """`__call__` over memory-bounded chunks, on `params.threads` threads (numpy and the k-d tree release the
        GIL); the same result whatever the thread count."""

        def run(sl):
            ls = None if lists is None else [x[sl] for x in lists]
            return self(model[sl], pos[sl], quat[sl], ctrl[sl], near[sl], ls, k)

        out = self.map(run, len(model), chunk)
        parts = np.concatenate([o[0] for o in out])
        near_ = np.concatenate([o[1] for o in out])
        low = np.concatenate([o[3] for o in out])
        if lists is None:
            lists = [np.concatenate([o[2][li] for o in out]) for li in range(len(self.dens.links))]
        return parts, near_, lists, low

    def map(self, run, n: int, chunk: int = 4096) -> list:
        """`run(slice)` over memory-bounded chunks of range(n), on `params.threads` threads, in order."""
        pieces = max(int(np.ceil(n / chunk)), min(self.p.threads, n), 1)
        bounds = np.linspace(0, n, pieces + 1).astype(int)
        sls = [slice(a, b) for a, b in zip(bounds[:-1], bounds[1:])]
        if self.p.threads > 1 and len(sls) > 1:
            if self._pool is None:
                self._pool = ThreadPoolExecutor(self.p.threads)
            return list(self._pool.map(run, sls))
        return [run(sl) for sl in sls]

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None

    def collision(self, model, pos, quat, xpos, xmat):
        """(cost, lowest point) at the grip and along the approach (`collision_grip`, `collision_sweep`)."""
        if self.jit is not None:
            return self.jit.collision(model, pos, quat, xpos, xmat)
        cost, low, c = self.collision_grip(pos, xpos, xmat)
        return self.collision_sweep(model, pos, quat, c[:, self.swept], cost, low)

    def collision_grip(self, pos, xpos, xmat):
        """Cost of the grip's spheres (object and table), the hand's lowest point, and the sphere centres."""
        p, geo = self.p, self.geo
        n = len(pos)
        c = np.empty((n, len(geo.sphere_radius), 3))
        for b, sl in self.sphere_slices:  # sphere centres, world: per body one batched product
            c[:, sl] = xpos[:, b, None] + np.matmul(geo.sphere_centre[None, sl], xmat[:, b].transpose(0, 2, 1))
        r = geo.sphere_radius
        pen = np.clip(r - self.field.sdf(c), 0.0, 0.2)
        cost = p.collision_weight * np.sum(np.expm1(p.collision_exponent * pen), axis=1)
        pen = np.clip(r - c[..., 2], 0.0, 0.2)
        cost += p.table_weight * np.sum(np.expm1(p.collision_exponent * pen), axis=1)
        low = np.min(c[..., 2] - r, axis=1)
        return cost, low, c

    def collision_floor(self, xpos, xmat, stride: int = 3):
        """A lower bound on `collision_grip`'s cost: the same terms over every `stride`-th sphere only (the
        costs are >= 0), scaled down by 1e-9 against rounding."""
        if self.jit is not None:
            return self.jit.collision_floor(xpos, xmat, stride)
        p, geo = self.p, self.geo
        idx = np.arange(0, len(geo.sphere_radius), stride)
        body, r = geo.sphere_body[idx], geo.sphere_radius[idx]
        c = xpos[:, body] + np.einsum("sj,nsij->nsi", geo.sphere_centre[idx], xmat[:, body])
        pen = np.clip(r - self.field.sdf(c), 0.0, 0.2)
        cost = p.collision_weight * np.sum(np.expm1(p.collision_exponent * pen), axis=1)
        pen = np.clip(r - c[..., 2], 0.0, 0.2)
        cost += p.table_weight * np.sum(np.expm1(p.collision_exponent * pen), axis=1)
        return cost * (1 - 1e-9)

    def collision_sweep(self, model, pos, quat, c_swept, cost, low):
        """`cost`, `low` plus the swept palm, wrist, forearm: their spheres (`c_swept`, world, at the grip) in the
        wrist frame, carried along the approach."""
        p = self.p
        rw = T.quat_to_mat(quat)
        sc = np.matmul(c_swept - pos[:, None], rw)  # R^T (x - p)
        for f in range(len(self.sweep_frac)):
            rf = np.matmul(rw, self.sweep_rot[model, f])  # wrist at that approach waypoint
            pf = pos + np.matmul(rw, self.sweep_pos[model, f][..., None])[..., 0]
            x = pf[:, None] + np.matmul(sc, rf.transpose(0, 2, 1))
            rad = self.sw_radius + p.sweep_inflation * self.sweep_frac[f]
            gain = 1 + p.sweep_weight_gain * self.sweep_frac[f]
            pen = np.clip(rad - self.field.sdf(x), 0.0, 0.2)
            cost = cost + gain * p.collision_weight * np.sum(np.expm1(p.collision_exponent * pen), axis=1)
            pen = np.clip(rad - x[..., 2], 0.0, 0.2)
            cost += gain * p.table_weight * np.sum(np.expm1(p.collision_exponent * pen), axis=1)
            low = np.minimum(low, np.min(x[..., 2] - rad, axis=1))
        return cost, low
