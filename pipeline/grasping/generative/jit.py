"""Compiled (numba) kernels of GM's objective (thesis Section 5.2.4, Eq. 5.8): the same terms as the numpy path of
`pipeline.grasping.generative.objective` (forward kinematics, configuration, collision at the grip and along the
approach, and the contact term over the candidates' listed kernels), one candidate at a time with no temporaries.

Why compiled: at the default settings the objective runs on a few thousand candidates at a time, so numpy's cost is
its per-call overhead and the (n, spheres, 3) temporaries, not the arithmetic; one loop per candidate keeps the
~25 bodies and ~100 spheres in cache.  The values differ from numpy's in the last bits (float order, no BLAS), so
the switch `grasping.gm.kernels` ("numpy" | "jit") keeps the numpy path as the reference (paired A/B:
docs/generative.md, "Speed").  Every kernel works element by element: results do not depend on chunking or the
thread count (`Objective.map` runs them on its threads; they release the GIL).

`Kernels(objective)` packs the constants once per generation; its methods take and return plain arrays.
"""

from __future__ import annotations

import numba
import numpy as np

from pipeline.grasping.generative.jit_transfer import JIT_OPTIONS
from pipeline.grasping.generative.model import FINGER_CTRL
from pipeline.sim import hand as H


@numba.njit(**JIT_OPTIONS)
def _joints(ctrl, act_joint, pas_joint, pas_src, ratio, out):
    """`hand.ctrl_to_joints` of one candidate into `out` (24,)."""
    out[:] = 0.0
    for a in range(act_joint.shape[0]):
        out[act_joint[a]] = ctrl[a]
    for f in range(pas_joint.shape[0]):
        out[pas_joint[f]] = min(max(ratio * ctrl[pas_src[f]], 0.0), 1.571)


@numba.njit(**JIT_OPTIONS)
def _quat_to_mat(q, r):
    n = np.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    w, x, y, z = q[0] / n, q[1] / n, q[2] / n, q[3] / n
    r[0, 0], r[0, 1], r[0, 2] = 1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)
    r[1, 0], r[1, 1], r[1, 2] = 2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)
    r[2, 0], r[2, 1], r[2, 2] = 2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)


@numba.njit(**JIT_OPTIONS)
def _fk_one(pos, quat, joints, parent, bpos, brot, h_start, h_col, h_anchor, h_k1, h_k2, xpos, xmat):
    """`HandFK.__call__` for one candidate: xpos (B, 3), xmat (B, 3, 3) filled in place."""
    rb = np.empty((3, 3))
    rq = np.empty((3, 3))
    for b in range(parent.shape[0]):
        p = parent[b]
        if p < 0:
            _quat_to_mat(quat, rb)
            pb0, pb1, pb2 = pos[0], pos[1], pos[2]
        else:
            pb0, pb1, pb2 = xpos[p, 0], xpos[p, 1], xpos[p, 2]
            for i in range(3):
                pb_i = xmat[p, i, 0] * bpos[b, 0] + xmat[p, i, 1] * bpos[b, 1] + xmat[p, i, 2] * bpos[b, 2]
                if i == 0:
                    pb0 += pb_i
                elif i == 1:
                    pb1 += pb_i
                else:
                    pb2 += pb_i
                for j in range(3):
                    rb[i, j] = (
                        xmat[p, i, 0] * brot[b, 0, j] + xmat[p, i, 1] * brot[b, 1, j] + xmat[p, i, 2] * brot[b, 2, j]
                    )
        for h in range(h_start[b], h_start[b + 1]):
            q = joints[h_col[h]]
            s, c1 = np.sin(q), 1.0 - np.cos(q)
            for i in range(3):
                for j in range(3):
                    a1 = rb[i, 0] * h_k1[h, 0, j] + rb[i, 1] * h_k1[h, 1, j] + rb[i, 2] * h_k1[h, 2, j]
                    a2 = rb[i, 0] * h_k2[h, 0, j] + rb[i, 1] * h_k2[h, 1, j] + rb[i, 2] * h_k2[h, 2, j]
                    rq[i, j] = rb[i, j] + s * a1 + c1 * a2
            a0, a1_, a2_ = h_anchor[h, 0], h_anchor[h, 1], h_anchor[h, 2]
            pb0 += (rb[0, 0] - rq[0, 0]) * a0 + (rb[0, 1] - rq[0, 1]) * a1_ + (rb[0, 2] - rq[0, 2]) * a2_
            pb1 += (rb[1, 0] - rq[1, 0]) * a0 + (rb[1, 1] - rq[1, 1]) * a1_ + (rb[1, 2] - rq[1, 2]) * a2_
            pb2 += (rb[2, 0] - rq[2, 0]) * a0 + (rb[2, 1] - rq[2, 1]) * a1_ + (rb[2, 2] - rq[2, 2]) * a2_
            rb[:, :] = rq
        xpos[b, 0], xpos[b, 1], xpos[b, 2] = pb0, pb1, pb2
        xmat[b] = rb


@numba.njit(**JIT_OPTIONS)
def fk(pos, quat, ctrl, fkc):
    """Forward kinematics (n, B, 3), (n, B, 3, 3) of wrist poses and actuator targets (n, 20)."""
    parent, bpos, brot, h_start, h_col, h_anchor, h_k1, h_k2, act_joint, pas_joint, pas_src, ratio = fkc
    n = pos.shape[0]
    nb = parent.shape[0]
    xpos = np.empty((n, nb, 3))
    xmat = np.empty((n, nb, 3, 3))
    jt = np.empty(24)
    for i in range(n):
        _joints(ctrl[i], act_joint, pas_joint, pas_src, ratio, jt)
        _fk_one(pos[i], quat[i], jt, parent, bpos, brot, h_start, h_col, h_anchor, h_k1, h_k2, xpos[i], xmat[i])
    return xpos, xmat


@numba.njit(**JIT_OPTIONS)
def _sdf(x0, x1, x2, fc):
    flat, origin, inv_voxel, top, stride = fc
    g0 = min(max((x0 - origin[0]) * inv_voxel, 0.0), top[0])
    g1 = min(max((x1 - origin[1]) * inv_voxel, 0.0), top[1])
    g2 = min(max((x2 - origin[2]) * inv_voxel, 0.0), top[2])
    return np.float64(flat[np.int64(g0) * stride[0] + np.int64(g1) * stride[1] + np.int64(g2)])


@numba.njit(**JIT_OPTIONS)
def _cost(pen, ce):
    """exp(ce x penetration) - 1, the penetration clipped to [0, 0.2] (most spheres are free: no expm1)."""
    if pen <= 0.0:
        return 0.0
    return np.expm1(ce * min(pen, 0.2))


@numba.njit(**JIT_OPTIONS)
def _grip(xpos, xmat, sph, fc, cp, stride, centres, cap=np.inf):
    """Grip collision of one candidate over every `stride`-th sphere: (object sum, table sum, lowest point); the
    sphere centres (world) go into `centres` (S, 3).  Stops (object sum inf) once the cost passes `cap`."""
    s_body, s_centre, s_radius = sph
    ce, cw, tw = cp[1], cp[0], cp[2]
    so, st, low = 0.0, 0.0, np.inf
    for s in range(0, s_body.shape[0], stride):
        b = s_body[s]
        c = s_centre[s]
        x0 = xpos[b, 0] + xmat[b, 0, 0] * c[0] + xmat[b, 0, 1] * c[1] + xmat[b, 0, 2] * c[2]
        x1 = xpos[b, 1] + xmat[b, 1, 0] * c[0] + xmat[b, 1, 1] * c[1] + xmat[b, 1, 2] * c[2]
        x2 = xpos[b, 2] + xmat[b, 2, 0] * c[0] + xmat[b, 2, 1] * c[1] + xmat[b, 2, 2] * c[2]
        centres[s, 0], centres[s, 1], centres[s, 2] = x0, x1, x2
        r = s_radius[s]
        so += _cost(r - _sdf(x0, x1, x2, fc), ce)
        st += _cost(r - x2, ce)
        low = min(low, x2 - r)
        if cw * so + tw * st > cap:
            return np.inf, st, low
    return so, st, low


@numba.njit(**JIT_OPTIONS)
def _sweep(model, pos, quat, centres, swc, fc, cp, cap=np.inf):
    """The swept palm, wrist and forearm (`Objective.collision_sweep`) of one candidate: (added cost, lowest);
    stops (cost inf) once the cost passes `cap`."""
    swept, sw_radius, sweep_pos, sweep_rot, sweep_frac = swc
    cw, ce, tw, infl, gain_k = cp[0], cp[1], cp[2], cp[3], cp[4]
    rw = np.empty((3, 3))
    _quat_to_mat(quat, rw)
    ns = swept.shape[0]
    sc = np.empty((ns, 3))
    for j in range(ns):
        s = swept[j]
        d0, d1, d2 = centres[s, 0] - pos[0], centres[s, 1] - pos[1], centres[s, 2] - pos[2]
        for a in range(3):
            sc[j, a] = d0 * rw[0, a] + d1 * rw[1, a] + d2 * rw[2, a]
    rf = np.empty((3, 3))
    cost, low = 0.0, np.inf
    for f in range(sweep_frac.shape[0]):
        sr = sweep_rot[model, f]
        sp = sweep_pos[model, f]
        for i in range(3):
            for k in range(3):
                rf[i, k] = rw[i, 0] * sr[0, k] + rw[i, 1] * sr[1, k] + rw[i, 2] * sr[2, k]
        pf0 = pos[0] + rw[0, 0] * sp[0] + rw[0, 1] * sp[1] + rw[0, 2] * sp[2]
        pf1 = pos[1] + rw[1, 0] * sp[0] + rw[1, 1] * sp[1] + rw[1, 2] * sp[2]
        pf2 = pos[2] + rw[2, 0] * sp[0] + rw[2, 1] * sp[1] + rw[2, 2] * sp[2]
        frac = sweep_frac[f]
        so, st = 0.0, 0.0
        for j in range(ns):
            x0 = pf0 + rf[0, 0] * sc[j, 0] + rf[0, 1] * sc[j, 1] + rf[0, 2] * sc[j, 2]
            x1 = pf1 + rf[1, 0] * sc[j, 0] + rf[1, 1] * sc[j, 1] + rf[1, 2] * sc[j, 2]
            x2 = pf2 + rf[2, 0] * sc[j, 0] + rf[2, 1] * sc[j, 1] + rf[2, 2] * sc[j, 2]
            rad = sw_radius[j] + infl * frac
            so += _cost(rad - _sdf(x0, x1, x2, fc), ce)
            st += _cost(rad - x2, ce)
            low = min(low, x2 - rad)
        gain = 1.0 + gain_k * frac
        cost += gain * cw * so + gain * tw * st
        if cost > cap:
            return np.inf, low
    return cost, low


@numba.njit(**JIT_OPTIONS)
def collision(model, pos, quat, xpos, xmat, sph, swc, fc, cp):
    """(cost, lowest point) of `Objective.collision` (grip and sweep) per candidate."""
    n = pos.shape[0]
    cost, low = np.empty(n), np.empty(n)
    centres = np.empty((sph[0].shape[0], 3))
    for i in range(n):
        so, st, lo = _grip(xpos[i], xmat[i], sph, fc, cp, 1, centres)
        c2, l2 = _sweep(model[i], pos[i], quat[i], centres, swc, fc, cp)
        cost[i] = cp[0] * so + cp[2] * st + c2
        low[i] = min(lo, l2)
    return cost, low


@numba.njit(**JIT_OPTIONS)
def collision_floor(xpos, xmat, sph, fc, cp, stride):
    """`Objective.collision_floor`: the grip's cost over every `stride`-th sphere, scaled down by 1e-9."""
    n = xpos.shape[0]
    out = np.empty(n)
    centres = np.empty((sph[0].shape[0], 3))
    for i in range(n):
        so, st, _ = _grip(xpos[i], xmat[i], sph, fc, cp, stride, centres)
        out[i] = (cp[0] * so + cp[2] * st) * (1 - 1e-9)
    return out


@numba.njit(**JIT_OPTIONS)
def _config_one(m, ctrl, near, cc):
    fingers, kern, logw, inv_bw = cc
    kc = kern.shape[1]
    win = 12
    lo = min(max(near - win, 0), max(kc - 2 * win - 1, 0))
    cnt = min(2 * win + 1, kc)
    e = np.empty(cnt)
    top, arg = -np.inf, 0
    for j in range(cnt):
        s = 0.0
        for d in range(fingers.shape[0]):
            z = (ctrl[fingers[d]] - kern[m, lo + j, d]) * inv_bw
            s += z * z
        e[j] = logw[m, lo + j] - 0.5 * s
        if e[j] > top:
            top, arg = e[j], j
    t = 0.0
    for j in range(cnt):
        t += np.exp(e[j] - top)
    return top + np.log(t), lo + arg


@numba.njit(**JIT_OPTIONS)
def config_ll(model, ctrl, near, cc):
    """`Objective.config_ll`: log C(h) over the window of kernels around `near`, and the nearest kernel."""
    n = model.shape[0]
    ll, nr = np.empty(n), np.empty(n, np.int64)
    for i in range(n):
        ll[i], nr[i] = _config_one(model[i], ctrl[i], near[i], cc)
    return ll, nr


@numba.njit(**JIT_OPTIONS)
def _contact_one(m, xmat, xpos, g, t_pos, t_quat, t_w, dc):
    """The contact term (Eq. 5.7, `Objective.contact`) of one candidate over its listed kernels `g` (L, k): rows of
    every link's tree points (`QueryDensities.all_pos` etc.)."""
    has, link_body, ref_conj, log_penalty, n_links, dp = dc
    pc2, inv2b2, kappa, cos_cut, missing, mode = dp[0], dp[1], dp[2], dp[3], dp[4], dp[5]
    floor = np.exp(missing)
    total = 0.0
    for li in range(has.shape[1]):
        if not has[m, li]:
            continue
        b = link_body[li]
        r = xmat[b]
        # rot_to_quat (Shepperd), normalised, w >= 0
        tr = r[0, 0] + r[1, 1] + r[2, 2]
        k, best = 0, tr
        for c in range(3):
            if r[c, c] > best:
                k, best = c + 1, r[c, c]
        ss = np.sqrt(max(1 + 2 * best - tr, 1e-12)) * 2
        if k == 0:
            q0, q1, q2, q3 = ss / 4, (r[2, 1] - r[1, 2]) / ss, (r[0, 2] - r[2, 0]) / ss, (r[1, 0] - r[0, 1]) / ss
        elif k == 1:
            q0, q1, q2, q3 = (r[2, 1] - r[1, 2]) / ss, ss / 4, (r[0, 1] + r[1, 0]) / ss, (r[0, 2] + r[2, 0]) / ss
        elif k == 2:
            q0, q1, q2, q3 = (r[0, 2] - r[2, 0]) / ss, (r[0, 1] + r[1, 0]) / ss, ss / 4, (r[1, 2] + r[2, 1]) / ss
        else:
            q0, q1, q2, q3 = (r[1, 0] - r[0, 1]) / ss, (r[0, 2] + r[2, 0]) / ss, (r[1, 2] + r[2, 1]) / ss, ss / 4
        nq = np.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
        q0, q1, q2, q3 = q0 / nq, q1 / nq, q2 / nq, q3 / nq
        # canonical: the reference's conjugate x q, on the w >= 0 hemisphere (the sign of q cancels)
        a = ref_conj[li]
        c0 = a[0] * q0 - a[1] * q1 - a[2] * q2 - a[3] * q3
        c1 = a[0] * q1 + a[1] * q0 + a[2] * q3 - a[3] * q2
        c2 = a[0] * q2 - a[1] * q3 + a[2] * q0 + a[3] * q1
        c3 = a[0] * q3 + a[1] * q2 - a[2] * q1 + a[3] * q0
        if c0 < 0:
            c0, c1, c2, c3 = -c0, -c1, -c2, -c3
        p0, p1, p2 = xpos[b, 0], xpos[b, 1], xpos[b, 2]
        dens = 0.0
        for j in range(g.shape[1]):
            r_ = g[li, j]
            d0, d1, d2 = p0 - t_pos[r_, 0], p1 - t_pos[r_, 1], p2 - t_pos[r_, 2]
            dd = d0 * d0 + d1 * d1 + d2 * d2
            dot = c0 * t_quat[r_, 0] + c1 * t_quat[r_, 1] + c2 * t_quat[r_, 2] + c3 * t_quat[r_, 3]
            if dd < pc2 and dot > cos_cut:
                dens += t_w[r_] * np.exp(min(-dd * inv2b2 + kappa * (dot - 1.0), 0.0))
        total += (np.log(max(dens, 1e-300)) if dens > floor else missing) + log_penalty[li, m]
    if mode == 1.0:  # mean
        return total / n_links[m]
    if mode == 2.0:  # gain
        return total - n_links[m] * missing
    return total


@numba.njit(**JIT_OPTIONS)
def _possible(bound, ll_old, u, temp):
    d = bound - ll_old
    return d >= 0 or u < np.exp(min(d, 0.0) / temp)


@numba.njit(**JIT_OPTIONS)
def anneal_step(model, pos, quat, ctrl, near, g, tab, ll_old, u, temp, fkc, cc, dc, sph, swc, fc, cp):
    """`staged.anneal_step` fused per candidate: parts (n, 3) (NaN where rejected on its bound), nearest config
    kernels, lowest point (0 where rejected)."""
    n = model.shape[0]
    parent = fkc[0]
    nb = parent.shape[0]
    parts = np.full((n, 3), np.nan)
    nr = np.empty(n, np.int64)
    low = np.zeros(n)
    xpos, xmat = np.empty((nb, 3)), np.empty((nb, 3, 3))
    jt = np.empty(24)
    centres = np.empty((sph[0].shape[0], 3))
    for i in range(n):
        m = model[i]
        _joints(ctrl[i], fkc[8], fkc[9], fkc[10], fkc[11], jt)
        _fk_one(pos[i], quat[i], jt, parent, fkc[1], fkc[2], fkc[3], fkc[4], fkc[5], fkc[6], fkc[7], xpos, xmat)
        config, nr[i] = _config_one(m, ctrl[i], near[i], cc)
        contact = _contact_one(m, xmat, xpos, g[i], tab[0], tab[1], tab[2], dc)
        if not _possible(contact + config, ll_old[i], u[i], temp):
            continue
        # Metropolis accepts only if contact + config - cost >= ll_old + temp log u: a larger cost (it only
        # grows, sphere by sphere) is a rejection, so the sums stop there (a margin against rounding)
        lim = ll_old[i] + temp * np.log(u[i])
        cap = contact + config - lim + 1e-9 * (1.0 + abs(contact) + abs(config) + abs(lim))
        so, st, lo = _grip(xpos, xmat, sph, fc, cp, 1, centres, cap)
        cost = cp[0] * so + cp[2] * st
        if not _possible(contact + config - cost, ll_old[i], u[i], temp):
            continue
        c2, l2 = _sweep(m, pos[i], quat[i], centres, swc, fc, cp, cap - cost)
        if c2 == np.inf:
            continue
        parts[i, 0], parts[i, 1], parts[i, 2] = contact, config, -(cost + c2)
        low[i] = min(lo, l2)
    return parts, nr, low


@numba.njit(**JIT_OPTIONS)
def contact(model, xpos, xmat, g, tab, dc):
    """The contact term per candidate over its listed kernels `g` (n, L, k) (rows of the tables `tab`)."""
    n = model.shape[0]
    out = np.empty(n)
    for i in range(n):
        out[i] = _contact_one(model[i], xmat[i], xpos[i], g[i], tab[0], tab[1], tab[2], dc)
    return out


NORMALISE = {"sum": 0.0, "mean": 1.0, "gain": 2.0}
_TABLES: dict[int, tuple] = {}  # id(HandFK) -> (the HandFK, its tables): the object kept, so its id is not reused


def fk_tables(geometry) -> tuple:
    """The hand's kinematic tree (`hand.HandFK`) and `hand.ctrl_to_joints`'s map as the arrays `fk` takes."""
    hf = geometry.fk
    key = id(hf)
    if key in _TABLES and _TABLES[key][0] is hf:
        return _TABLES[key][1]
    h_start, h_col, h_anchor, h_k1, h_k2 = [0], [], [], [], []
    for b in range(len(hf.body_ids)):
        for col, anchor, k1, k2 in hf.hinges[b]:
            h_col.append(col)
            h_anchor.append(np.zeros(3) if anchor is None else anchor)
            h_k1.append(k1)
            h_k2.append(k2)
        h_start.append(len(h_col))
    fingers = ("FF", "MF", "RF", "LF")
    f64 = np.ascontiguousarray
    tables = (hf.parent.astype(np.int64), f64(hf.pos, float), f64(hf.rot, float), np.array(h_start, np.int64),
                    np.array(h_col, np.int64), f64(np.array(h_anchor, float)), f64(np.array(h_k1, float)),
                    f64(np.array(h_k2, float)), np.array([H.JOINTS.index(a) for a in H.ACTUATORS], np.int64),
                    np.array([H.JOINTS.index(f + "J0") for f in fingers], np.int64),
                    np.array([H.ACTUATORS.index(f + "J1") for f in fingers], np.int64), float(H.TENDON_RATIO))  # fmt: skip
    _TABLES[key] = (hf, tables)
    return tables


def hand_fk(geometry, pos, quat, ctrl):
    """`geometry.fk(pos, quat, hand.ctrl_to_joints(ctrl))` compiled: body poses (n, B, 3), (n, B, 3, 3)."""
    n = max(len(pos), len(quat), len(ctrl))
    b = lambda x, k: np.ascontiguousarray(np.broadcast_to(np.asarray(x, float), (n, k)))  # noqa: E731
    return fk(b(pos, 3), b(quat, 4), b(ctrl, H.NCTRL), fk_tables(geometry))


class Kernels:
    """The constants of one `Objective` packed for the compiled kernels (module docstring)."""

    def __init__(self, obj):
        p, geo = obj.p, obj.geo
        f64 = np.ascontiguousarray
        self.fkc = fk_tables(geo)
        self.cc = (np.flatnonzero(FINGER_CTRL).astype(np.int64), f64(obj.cfg_fingers, float),
                   f64(obj.cfg_logw, float), 1.0 / p.config_bandwidth)  # fmt: skip
        self.sph = (geo.sphere_body.astype(np.int64), f64(geo.sphere_centre, float), f64(geo.sphere_radius, float))
        self.swc = (obj.swept.astype(np.int64), f64(obj.sw_radius, float), f64(obj.sweep_pos, float),
                    f64(obj.sweep_rot, float), f64(obj.sweep_frac, float))  # fmt: skip
        fld = obj.field
        self.fc = (fld.grid.reshape(-1), f64(fld.origin, float), 1.0 / fld.voxel, f64(fld.top, float),
                   f64(fld.stride, np.int64))  # fmt: skip
        self.cp = np.array([p.collision_weight, p.collision_exponent, p.table_weight, p.sweep_inflation,
                            p.sweep_weight_gain])  # fmt: skip
        dens = obj.dens
        if dens.links:
            self.dc = (dens.has, obj.link_body.astype(np.int64), f64(dens.ref_conj, float),
                       f64(dens.log_penalty, float), obj.n_links.astype(float),
                       np.array([p.position_cutoff**2, 0.5 / p.position_bandwidth**2, p.orientation_concentration,
                                 dens.cos_cut, p.missing_contact_log, NORMALISE[p.contact_normalise]]))  # fmt: skip
            self.tab = (f64(dens.all_pos, float), f64(dens.all_quat, float), f64(dens.all_wscale, float))
            self.offset = dens.offset.astype(np.int64)

    def fk(self, pos, quat, ctrl):
        return fk(np.ascontiguousarray(pos, float), np.ascontiguousarray(quat, float),
                  np.ascontiguousarray(ctrl, float), self.fkc)  # fmt: skip

    def config_ll(self, model, ctrl, near):
        return config_ll(model.astype(np.int64), np.ascontiguousarray(ctrl, float), near.astype(np.int64), self.cc)

    def collision(self, model, pos, quat, xpos, xmat):
        return collision(model.astype(np.int64), np.ascontiguousarray(pos, float), np.ascontiguousarray(quat, float),
                         xpos, xmat, self.sph, self.swc, self.fc, self.cp)  # fmt: skip

    def collision_floor(self, xpos, xmat, stride: int = 3):
        return collision_floor(xpos, xmat, self.sph, self.fc, self.cp, stride)

    def rows(self, lists) -> np.ndarray:
        """(n, L, k) rows of the listed kernels in the tables (`QueryDensities.gather`'s indices)."""
        return np.ascontiguousarray(np.stack(lists, axis=1) + self.offset[None, :, None])

    def contact(self, model, xpos, xmat, g):
        return contact(model.astype(np.int64), xpos, xmat, g, self.tab, self.dc)

    def anneal_step(self, model, pos, quat, ctrl, near, g, ll_old, u, temp):
        return anneal_step(model.astype(np.int64), np.ascontiguousarray(pos, float), np.ascontiguousarray(quat, float),
                           np.ascontiguousarray(ctrl, float), near.astype(np.int64), np.ascontiguousarray(g), self.tab,
                           np.ascontiguousarray(ll_old, float), np.ascontiguousarray(u, float), float(temp),
                           self.fkc, self.cc, self.dc, self.sph, self.swc, self.fc, self.cp)  # fmt: skip
