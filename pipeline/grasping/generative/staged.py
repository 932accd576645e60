"""Staged evaluation of GM's objective (thesis Section 5.2.4, Eq. 5.8) with likelihood bounds: the same decisions
as evaluating every term of every candidate, at a fraction of the cost.

Eq. 5.8's terms are contact (sum_i log Q_i, Eq. 5.7), configuration (log C) and minus a collision cost >= 0.  The
contact term of a model is bounded above by `Objective.contact_bound` (every listed kernel adds at most its
weight; floored at the missing-contact log), and the collision cost below by the cost of any subset of its spheres
(`Objective.collision_floor`: every third grip sphere), so after the cheap terms a candidate's log-likelihood is at
most  bound(model) + log C - partial cost.  Two places use it:

* Seeds (the first pruning, 5.2.4): only the top `prune_fraction` survive.  Candidates are completed (every
  sphere, the swept approach, the query densities with their k-d tree look-ups) in blocks, in decreasing order of
  their bound, until the k-th best completed log-likelihood is at least every remaining bound; the others cannot
  be among the top k and are never completed (log-likelihood -inf, no neighbour lists).  Completion evaluates the
  seed afresh (forward kinematics included), so the survivors, and every value they carry, are those of a full
  evaluation.
* Annealing (Metropolis): the uniform draw of each proposal's acceptance test is taken before its evaluation (the
  same draw of the same stream); after log C and the contact term, a proposal whose bound (contact + log C, then
  minus the grip's collision cost) already fails the test is rejected without the rest of its collision terms.
  Accepted proposals are evaluated in full, so the chain is the same as with full evaluation.

Completion stays per element (no term of one candidate depends on another), so thread count and chunking do not
change results.
"""

from __future__ import annotations

import numpy as np

from pipeline.grasping.generative.objective import Objective


def _possible(bound, ll_old, u, temp):
    """Whether a proposal whose log-likelihood is at most `bound` can pass Metropolis's test with draw `u`."""
    d = bound - ll_old
    return (d >= 0) | (u < np.exp(np.minimum(d, 0) / temp))


def anneal_step(obj: Objective, model, pos, quat, ctrl, near, kern, ll_old, u, temp):
    """Parts (n, 3) (NaN where the proposal was rejected on its bound), nearest config kernels and the
    below-the-table flags of proposals (`Objective.__call__` with the candidates' neighbour lists, whose kernels
    `kern` holds: `QueryDensities.gather`)."""

    def run_jit(sl):
        with obj.timer("fused"):
            g = kern[0][sl]  # the listed kernels' rows (`Objective.gather`)
            return obj.jit.anneal_step(model[sl], pos[sl], quat[sl], ctrl[sl], near[sl], g, ll_old[sl], u[sl], temp)

    def run(sl):
        t = obj.timer
        m, p_, q_, lo, us = model[sl], pos[sl], quat[sl], ll_old[sl], u[sl]
        n = len(m)
        with t("fk"):
            xpos, xmat = obj.kinematics(p_, q_, ctrl[sl])
        with t("config"):
            config, nr = obj.config_ll(m, ctrl[sl], near[sl])
        with t("density"):
            contact, _ = obj.contact(m, xpos, xmat, [], kern=None if kern is None else tuple(x[sl] for x in kern))
        with t("collision"):  # the collision cost is >= 0: contact + config bounds the log-likelihood
            i1 = np.flatnonzero(_possible(contact + config, lo, us, temp))
            cost, low, c = obj.collision_grip(p_[i1], xpos[i1], xmat[i1])
            keep = _possible(contact[i1] + config[i1] - cost, lo[i1], us[i1], temp)
            i2, cost, low, c = i1[keep], cost[keep], low[keep], c[keep]
            cost, low = obj.collision_sweep(m[i2], p_[i2], q_[i2], c[:, obj.swept], cost, low)
        parts = np.full((n, 3), np.nan)
        parts[i2] = np.column_stack([contact[i2], config[i2], -cost])
        low_ = np.zeros(n, float)
        low_[i2] = low
        return parts, nr, low_

    out = obj.map(run if obj.jit is None or kern is None else run_jit, len(model))
    parts = np.concatenate([o[0] for o in out])
    return parts, np.concatenate([o[1] for o in out]), np.concatenate([o[2] for o in out]) < -obj.p.table_drop


def evaluate_seeds(obj: Objective, model, pos, quat, ctrl, near, keep: int, k: int):
    """(parts, near, lists, low) of `Objective.batch` for the seeds that can be among the top `keep` (module
    docstring); the others get contact -inf and padding lists."""
    p, t = obj.p, obj.timer
    n = len(model)
    bound_c = obj.contact_bound(k)

    def first(sl):
        with t("fk"):
            xpos, xmat = obj.kinematics(pos[sl], quat[sl], ctrl[sl])
        with t("config"):
            config, nr = obj.config_ll(model[sl], ctrl[sl], near[sl])
        with t("collision"):
            floor = obj.collision_floor(xpos, xmat)
        return config, nr, floor

    out = obj.map(first, n)
    config, near_, floor = (np.concatenate([o[i] for o in out]) for i in range(3))
    bound = bound_c[model] + config - floor
    order = np.argsort(-bound, kind="stable")
    contact, cost = np.full(n, -np.inf), np.zeros(n)
    low = np.zeros(n, float)
    lists = [np.full((n, k), ld.tree.n, np.int32) for ld in obj.dens.links]
    done = np.zeros(n, bool)
    block = max(keep // 4, 256)
    start, kth = 0, -np.inf
    while start < n and bound[order[start]] >= kth:
        todo = np.sort(order[start : start + (keep if start == 0 else block)])
        start += len(todo)

        def rest(sl, idx=todo):  # the full evaluation of these seeds (forward kinematics again)
            i = idx[sl]
            with t("fk"):
                xpos, xmat = obj.kinematics(pos[i], quat[i], ctrl[i])
            with t("collision"):
                c_, l_ = obj.collision(model[i], pos[i], quat[i], xpos, xmat)
            with t("density"):
                ct, ls = obj.contact(model[i], xpos, xmat, None, k)
            return c_, l_, ct, ls

        res = obj.map(rest, len(todo))
        cost[todo] = np.concatenate([r[0] for r in res])
        low[todo] = np.concatenate([r[1] for r in res])
        contact[todo] = np.concatenate([r[2] for r in res])
        for li in range(len(lists)):
            lists[li][todo] = np.concatenate([r[3][li] for r in res])
        done[todo] = True
        ll = np.where(done, contact + config - cost, -np.inf)
        kth = np.partition(ll, n - keep)[n - keep] if keep <= n else -np.inf
    parts = np.column_stack([contact, config, -cost])
    return parts, near_, lists, low < -p.table_drop
