"""GM's staged evaluation (thesis 5.2.4, Eq. 5.8; `pipeline.grasping.generative.staged`): the likelihood bounds
hold, and generation with them gives the candidates of evaluating every term of every candidate (a reference loop
kept here: the generation before the staged evaluation)."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from pipeline.core import transforms as T  # noqa: E402
from pipeline.grasping.generative import generation as GN  # noqa: E402
from pipeline.grasping.generative import hand_geometry as HG  # noqa: E402
from pipeline.grasping.generative import model as G  # noqa: E402
from pipeline.grasping.generative import objective as OBJ  # noqa: E402
from pipeline.grasping.generative import staged as ST  # noqa: E402
from pipeline.grasping.generative import transfer as XFER  # noqa: E402
from pipeline.sim import hand as H  # noqa: E402
from tests.helpers import gm as GMH  # noqa: E402

FAST = G.GMParams(n_seeds=3000, anneal_steps=(4, 12), query_kernels=1000, neighbour_refresh=5)


@pytest.fixture(scope="module")
def setup(executor):
    """Two models (a side power grasp of a can from two views) and a 10 % larger can's cloud."""
    return GMH.can_models_and_larger_cloud(executor, n_views=2)


def objective(models, cloud, params, rng):
    geo = HG.hand_geometry()
    dens = XFER.build_query_densities(models, cloud, rng, params, geo)
    return OBJ.Objective(models, dens, OBJ.CollisionField(cloud, params), geo, params, GN.Timer()), dens, geo


def reference_generate(models, cloud, rng, params):
    """Generation as it was before the staged evaluation: every term of every seed and proposal."""
    obj, dens, geo = objective(models, cloud, params, rng)
    s = GN.seed(models, dens, geo, params.n_seeds, rng, params)
    s.parts, s.near, ls, s.low = obj.batch(s.model, s.pos, s.quat, s.ctrl, s.near)
    s.lists = ls if params.neighbour_list == params.density_neighbours else None
    a1, a2 = params.anneal_steps
    temps = np.linspace(params.temperature[0], params.temperature[1], a1 + a2)
    palm, lo_hi, nf = H.palm_offset()[0], H.ctrl_range(), int(G.FINGER_CTRL.sum())
    for phase in (temps[:a1], temps[a1:]):
        s = GN._prune(s, params.prune_fraction)
        n = len(s.model)
        for step, temp in enumerate(phase):
            if step % params.neighbour_refresh == 0 and not (step == 0 and s.lists is not None):
                s.parts, s.near, s.lists, s.low = obj.batch(s.model, s.pos, s.quat, s.ctrl, s.near, None,
                                                            params.neighbour_list)  # fmt: skip
            dq = T.rotvec_to_quat(rng.normal(0, 2 * temp / np.sqrt(params.step_rotation_concentration), (n, 3)))
            centre = s.pos + T.quat_rotate(s.quat, palm)
            quat = T.normalise(T.quat_mul(dq, s.quat))
            pos = centre + T.quat_rotate(dq, s.pos - centre) + rng.normal(0, params.step_translation * temp, (n, 3))
            ctrl = s.ctrl.copy()
            ctrl[:, G.FINGER_CTRL] += rng.normal(0, params.step_joints * temp, (n, nf))
            ctrl = np.clip(ctrl, lo_hi[:, 0], lo_hi[:, 1])
            parts, near, _, low = obj.batch(s.model, pos, quat, ctrl, s.near, s.lists)
            d = parts.sum(axis=1) - s.ll
            acc = (d >= 0) | (rng.random(n) < np.exp(np.minimum(d, 0) / temp))
            s.pos[acc], s.quat[acc], s.ctrl[acc], s.near[acc] = pos[acc], quat[acc], ctrl[acc], near[acc]
            s.parts[acc], s.low[acc] = parts[acc], low[acc]
    return s.take(np.argsort(-s.ll, kind="stable"))


def test_generation_equals_the_full_evaluation(setup):
    """The same seed gives the same ranked candidates, bit for bit, as evaluating everything (the bounds only
    skip work whose result could not matter), on one thread and on two."""
    models, cloud = setup
    ref = reference_generate(models, cloud, np.random.default_rng(3), FAST)
    for threads in (1, 2):
        g = GN.generate(models, cloud, np.random.default_rng(3), G.GMParams(**{**FAST.__dict__, "threads": threads}))
        assert len(g) == len(ref.model)
        assert np.array_equal(g.log_likelihood, ref.ll)
        assert np.array_equal(g.ll_collision, ref.parts[:, 2]) and np.array_equal(g.below_table, ref.low)
        w, _ = GN.waypoints_for(models, ref, FAST)
        assert np.array_equal(g.waypoints, w)


def test_contact_bound_holds_and_seed_pruning_skips_most_seeds(setup):
    """`contact_bound` is above every seed's contact term; `evaluate_seeds` completes only part of the seeds yet
    keeps the full evaluation's survivors with their parts and neighbour lists."""
    models, cloud = setup
    p = G.GMParams(**{**FAST.__dict__, "n_seeds": 4000})
    rng = np.random.default_rng(11)
    obj, dens, geo = objective(models, cloud, p, rng)
    s = GN.seed(models, dens, geo, p.n_seeds, rng, p)
    parts, near, lists, low = obj.batch(s.model, s.pos, s.quat, s.ctrl, s.near)
    bound = obj.contact_bound(p.density_neighbours)
    assert np.all(parts[:, 0] <= bound[s.model])
    # known answer: per modelled link the log of its k heaviest kernels' weight x count (floored at the
    # missing-contact log) plus its penalty; `gain` then adds -missing per modelled link
    expect = np.zeros(len(models))
    for ld in dens.links:
        for m in np.flatnonzero(ld.count > 0):
            w = np.sort(ld.weight[ld.model == m])[::-1][: p.density_neighbours] * ld.count[m]
            expect[m] += max(np.log(w.sum()), p.missing_contact_log) + ld.log_penalty[m] - p.missing_contact_log
    assert np.allclose(bound, expect, rtol=1e-5, atol=1e-5) and np.all(bound >= expect)
    keep = 400
    p2, n2, l2, low2 = ST.evaluate_seeds(obj, s.model, s.pos, s.quat, s.ctrl, s.near, keep, p.density_neighbours)
    top = np.argsort(-parts.sum(axis=1), kind="stable")[:keep]
    top2 = np.argsort(-p2.sum(axis=1), kind="stable")[:keep]
    assert np.array_equal(top, top2)
    assert np.array_equal(p2[top], parts[top]) and np.array_equal(low2[top], low[top])
    assert np.array_equal(n2[top], near[top])
    assert all(np.array_equal(a[top], b[top]) for a, b in zip(l2, lists))
    completed = np.isfinite(p2[:, 0]).mean()
    assert completed < 0.9, completed  # the bound spares work


def test_anneal_step_agrees_with_the_full_evaluation(setup):
    """Proposals `anneal_step` evaluates carry the full evaluation's parts; those it rejects on their bound would
    have failed Metropolis's test; the listed kernels (`gather`) give `density`'s values link by link."""
    models, cloud = setup
    rng = np.random.default_rng(2)
    obj, dens, geo = objective(models, cloud, FAST, rng)
    s = GN.seed(models, dens, geo, 600, rng, FAST)
    s.parts, s.near, s.lists, s.low = obj.batch(s.model, s.pos, s.quat, s.ctrl, s.near, None, FAST.neighbour_list)
    n = len(s.model)
    pos = s.pos + rng.normal(0, 0.003, (n, 3))
    ctrl = s.ctrl.copy()
    ctrl[:, G.FINGER_CTRL] += rng.normal(0, 0.02, (n, int(G.FINGER_CTRL.sum())))
    full, near, _, low = obj.batch(s.model, pos, s.quat, ctrl, s.near, s.lists)
    u, temp = rng.random(n), 0.5
    parts, near2, low2 = ST.anneal_step(obj, s.model, pos, s.quat, ctrl, s.near, obj.gather(s.lists), s.ll, u, temp)
    kern = dens.gather(s.lists)
    done = ~np.isnan(parts[:, 0])
    assert 0 < done.sum() < n
    assert np.array_equal(parts[done], full[done]) and np.array_equal(low2[done], low[done])
    assert np.array_equal(near2, near)
    d = full.sum(axis=1) - s.ll
    accept = (d >= 0) | (u < np.exp(np.minimum(d, 0) / temp))
    assert not np.any(accept & ~done)
    # pairs over all links at once = the link-by-link density
    xpos, xmat = obj.kinematics(pos, s.quat, ctrl)
    for li, ld in enumerate(dens.links):
        sel = np.flatnonzero(dens.has[s.model, li])
        lp, lq = xpos[sel, ld.body], T.rot_to_quat(xmat[sel, ld.body])
        one = dens.density(li, s.lists[li][sel], lp, lq)
        pairs = dens.density_pairs(np.full(len(sel), li), tuple(x[sel, li] for x in kern), lp, lq)
        assert np.array_equal(one, pairs)


def test_collision_field_equals_looking_up_every_voxel(setup):
    """The distance field looks up only voxels the distance transform cannot rule out; the grid is the one of
    looking every voxel up in the cloud's k-d tree (the field of 5.2.4's collision term, bit for bit)."""
    from scipy.spatial import cKDTree

    _, cloud = setup
    p = G.GMParams()
    for pts in (cloud.points, cloud.points[::7]):
        c = type(cloud)(pts, cloud.normals[: len(pts)] if len(pts) == len(cloud) else cloud.normals[::7],
                        cloud.k1[: len(pts)], cloud.k2[: len(pts)], cloud.dir1[: len(pts)])  # fmt: skip
        f = OBJ.CollisionField(c, p)
        v, bound, nrm = p.collision_voxel, p.collision_margin, c.normals
        axes = [f.lo[k] + v * np.arange(f.shape[k]) for k in range(3)]
        x = np.stack([a.ravel() for a in np.meshgrid(*axes, indexing="ij")], axis=1)
        dist, j = cKDTree(pts).query(x, distance_upper_bound=bound)
        far = ~np.isfinite(dist)
        j = np.where(far, 0, j)
        rel = x - pts[j]
        s = np.sum(rel * nrm[j], axis=1)
        lateral = np.sqrt(np.maximum(np.sum(rel * rel, axis=1) - s * s, 0.0))
        under = (s < 0) & (lateral < p.surface_lateral)
        sdf = np.where(under & (-s <= p.free_space_depth), s, np.where(under, -s - p.free_space_depth, dist))
        sdf = np.where(far, bound, sdf).astype(np.float32).reshape(tuple(f.shape))
        assert np.array_equal(f.grid[1:-1, 1:-1, 1:-1], sdf)
        assert 0.05 < far.mean() < 0.95  # both kinds of voxel occur
