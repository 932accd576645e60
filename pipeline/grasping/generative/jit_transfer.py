"""Compiled (numba) kernels of the transfer of GM's contact models to a new cloud (thesis Section 5.2.3, Eq. 5.7;
`pipeline.grasping.generative.transfer`): the feature match of proposed contact kernels, and the whole Monte Carlo
draw of one link's query kernels.

`match` takes its uniform draws from the caller (numpy's stream), so the "stream" sampler draws exactly what the
numpy loop does.  `draw_link` ("compiled", the default `grasping.gm.query_sampler`) runs the same procedure for
every (model, link) member of a link in one call, with numba's own generator seeded once per link from the scene's
stream: the same distribution of query kernels, a different sample of it (docs/generative.md, "Speed").  Per
member: the cloud points whose features lie within the cut-off of its feature range ("another point" only among
those, every other point's weights vanish); per query kernel a uniform point, `nr` uniformly proposed contact
kernels weighted w_k x match, one kept by weight (sampling-importance-resampling), up to `retries` other points
while every weight vanishes; a member with a kernel that still fails is redrawn whole with its feature bandwidth
doubled, at most `max_doublings` times, and keeps no kernels after that.
"""

from __future__ import annotations

import numba
import numpy as np

#: numba options of every GM kernel (this module's and `jit`'s): the GIL released for the objective's threads,
#: compiled once into the cache, numpy's float semantics (so the numpy references match to the last bits).
JIT_OPTIONS = {"nogil": True, "cache": True, "error_model": "numpy"}


@numba.njit(**JIT_OPTIONS)
def _pairwise(a):
    """numpy's pairwise sum of a short row (`np.add.reduce` for up to 128 elements), in its order."""
    n = a.shape[0]
    if n < 8:
        s = 0.0
        for i in range(n):
            s += a[i]
        return s
    r = a[:8].copy()
    i = 8
    while i < n - n % 8:
        for j in range(8):
            r[j] += a[i + j]
        i += 8
    s = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]))
    while i < n:
        s += a[i]
        i += 1
    return s


@numba.njit(**JIT_OPTIONS)
def match(mem, pts, r1, r2, seg, sizes, bw, doublings, feats, kf, kw, cutoff2):
    """`transfer`'s feature match of proposed kernels (sampling-importance-resampling) from its two uniform draws
    `r1` (n, proposals) and `r2` (n,): the kept kernel and the estimated summed match weight per (member, point)."""
    n, nr = r1.shape
    kept, wsum = np.empty(n, np.int64), np.empty(n)
    g = np.empty(nr)
    kk = np.empty(nr, np.int64)
    for i in range(n):
        m = mem[i]
        s0 = 1.0 / (bw[m, 0] * 2.0 ** doublings[m])
        s1 = 1.0 / (bw[m, 1] * 2.0 ** doublings[m])
        for j in range(nr):
            kk[j] = seg[m] + np.int64(r1[i, j] * sizes[m])
        gs = _weigh(feats[pts[i], 0], feats[pts[i], 1], kk, s0, s1, kf, kw, cutoff2, g)
        kept[i] = kk[_pick(g, r2[i] * gs)]
        wsum[i] = gs / nr * sizes[m]
    return kept, wsum


@numba.njit(**JIT_OPTIONS)
def _weigh(f0, f1, kk, s0, s1, kf, kw, cutoff2, g):
    """The proposed kernels `kk`'s weights w_k x feature match at a point of features (f0, f1) into `g`, and their
    sum (numpy's pairwise order)."""
    for j in range(kk.shape[0]):
        k = kk[j]
        z0 = (f0 - kf[k, 0]) * s0
        z1 = (f1 - kf[k, 1]) * s1
        d2 = z0 * z0 + z1 * z1
        g[j] = (np.exp(-0.5 * d2) if d2 < cutoff2 else 0.0) * kw[k]
    return _pairwise(g)


@numba.njit(**JIT_OPTIONS)
def _pick(g, target):
    """The proposal drawn by weight: how many running sums of `g` lie below `target` (= u x their total)."""
    pick, c = 0, 0.0
    for j in range(g.shape[0]):
        c += g[j]
        if c < target:
            pick += 1
    return min(pick, g.shape[0] - 1)


@numba.njit(**JIT_OPTIONS)
def draw_link(seed, feats, kf, kw, seg, sizes, bw, nq, nr, cutoff, retries, max_doublings):
    """One link's query-kernel draw for all its members (module docstring): the cloud point, kept contact kernel
    and estimated summed match weight of each of the `nq` kernels per member (weight 0: the member failed), and
    each member's bandwidth doublings."""
    np.random.seed(seed)
    nmem, npts = sizes.shape[0], feats.shape[0]
    chosen_pt = np.zeros((nmem, nq), np.int64)
    chosen_k = np.zeros((nmem, nq), np.int64)
    chosen_w = np.zeros((nmem, nq))
    doublings = np.zeros(nmem, np.int64)
    cand = np.empty(npts, np.int64)
    g = np.empty(nr)
    kk = np.empty(nr, np.int64)
    cutoff2 = cutoff * cutoff
    for m in range(nmem):
        lo0, hi0 = kf[seg[m], 0], kf[seg[m], 0]
        lo1, hi1 = kf[seg[m], 1], kf[seg[m], 1]
        for k in range(seg[m] + 1, seg[m + 1]):
            lo0, hi0 = min(lo0, kf[k, 0]), max(hi0, kf[k, 0])
            lo1, hi1 = min(lo1, kf[k, 1]), max(hi1, kf[k, 1])
        d = 0
        while True:
            scale = 2.0**d
            r0, r1 = cutoff * bw[m, 0] * scale, cutoff * bw[m, 1] * scale
            nc = 0
            for p in range(npts):
                if lo0 - r0 <= feats[p, 0] <= hi0 + r0 and lo1 - r1 <= feats[p, 1] <= hi1 + r1:
                    cand[nc] = p
                    nc += 1
            ok = nc > 0
            s0, s1 = 1.0 / (bw[m, 0] * scale), 1.0 / (bw[m, 1] * scale)
            for q in range(nq if ok else 0):
                found = False
                for _ in range(retries + 1):
                    p = cand[np.random.randint(0, nc)]
                    for j in range(nr):
                        kk[j] = seg[m] + np.int64(np.random.random() * sizes[m])
                    gs = _weigh(feats[p, 0], feats[p, 1], kk, s0, s1, kf, kw, cutoff2, g)
                    if gs > 0.0:
                        chosen_pt[m, q], chosen_k[m, q] = p, kk[_pick(g, np.random.random() * gs)]
                        chosen_w[m, q] = gs / nr * sizes[m]
                        found = True
                        break
                if not found:
                    ok = False
                    break
            if ok:
                break
            chosen_w[m, :] = 0.0
            if d >= max_doublings:
                break
            d += 1
        doublings[m] = d
    return chosen_pt, chosen_k, chosen_w, doublings
