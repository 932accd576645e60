"""GM's compiled objective (`pipeline.grasping.generative.jit`, `grasping.gm.kernels` "jit") against the numpy
reference path ("numpy"): the same terms to rounding, the same Metropolis decisions, the same candidates."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from pipeline.core.config import ConfigError, validate_config  # noqa: E402
from pipeline.grasping.generative import generation as GN  # noqa: E402
from pipeline.grasping.generative import hand_geometry as HG  # noqa: E402
from pipeline.grasping.generative import model as G  # noqa: E402
from pipeline.grasping.generative import objective as OBJ  # noqa: E402
from pipeline.grasping.generative import staged as ST  # noqa: E402
from pipeline.grasping.generative import support as SP  # noqa: E402
from pipeline.grasping.generative import transfer as XFER  # noqa: E402
from tests.helpers import gm as GMH  # noqa: E402

# The stream sampler, so that the densities' feature match (`jit_transfer.match`) is compared on the same draws.
SMALL = G.GMParams(n_seeds=1500, anneal_steps=(3, 6), query_kernels=500, neighbour_refresh=3, query_sampler="stream")


@pytest.fixture(scope="module")
def can(executor):
    """One model (a side power grasp of a can, one view) and a 10 % larger can's cloud."""
    return GMH.can_models_and_larger_cloud(executor, n_views=1)


def params(kernels: str) -> G.GMParams:
    return G.GMParams(**{**SMALL.__dict__, "kernels": kernels})


def close(a, b):
    return np.allclose(a, b, rtol=1e-12, atol=1e-12)


def test_compiled_terms_equal_the_numpy_reference(can):
    """Forward kinematics, configuration, collision (grip, sweep, floor), contact and the fused annealing step of
    the compiled kernels equal the numpy path's on the same candidates (to rounding), and so do the densities'
    feature match (the same draws) and the support check's forward kinematics."""
    models, cloud = can
    geo = HG.hand_geometry()
    dens = {k: XFER.build_query_densities(models, cloud, np.random.default_rng(1), params(k), geo) for k in OBJ.KERNELS}
    for a, b in zip(dens["jit"].links, dens["numpy"].links):
        assert np.array_equal(a.pos, b.pos) and close(a.weight, b.weight)
    field = OBJ.CollisionField(cloud, SMALL)
    obj = {k: OBJ.Objective(models, dens["numpy"], field, geo, params(k), GN.Timer()) for k in OBJ.KERNELS}
    rng = np.random.default_rng(2)
    s = GN.seed(models, dens["numpy"], geo, 800, rng, params("numpy"))
    out = {k: o.batch(s.model, s.pos, s.quat, s.ctrl, s.near, None, SMALL.neighbour_list) for k, o in obj.items()}
    (pj, nj, lj, lowj), (pn, nn, ln, lown) = out["jit"], out["numpy"]
    assert close(pj, pn) and np.array_equal(nj, nn) and np.array_equal(lowj, lown)
    assert all(np.array_equal(a, b) for a, b in zip(lj, ln))
    assert np.ptp(pn[:, 2]) > 1 and np.ptp(pn[:, 0]) > 1  # the terms vary: collisions and contacts happen
    xj, xn = obj["jit"].kinematics(s.pos, s.quat, s.ctrl), obj["numpy"].kinematics(s.pos, s.quat, s.ctrl)
    assert close(xj[0], xn[0]) and close(xj[1], xn[1])
    assert close(obj["jit"].collision_floor(*xn), obj["numpy"].collision_floor(*xn))
    n = len(s.model)
    pos = s.pos + rng.normal(0, 0.003, (n, 3))
    ll, u = pn.sum(axis=1), rng.random(n)
    for temp in (1.0, 0.2):
        step = {k: ST.anneal_step(o, s.model, pos, s.quat, s.ctrl, s.near, o.gather(ln), ll, u, temp)
                for k, o in obj.items()}  # fmt: skip
        full = obj["numpy"].batch(s.model, pos, s.quat, s.ctrl, s.near, ln)[0]
        d = full.sum(axis=1) - ll
        accept = (d >= 0) | (u < np.exp(np.minimum(d, 0) / temp))
        (a, na, la), (b, nb, lb) = step["jit"], step["numpy"]
        done = ~np.isnan(a[:, 0])
        assert 0 < accept.sum() < n and np.array_equal(na, nb)
        assert not np.any(accept & ~done)  # a proposal it stops early would have been rejected
        assert close(a[accept], full[accept]) and np.array_equal(la[accept], lb[accept])
    w, cl = GN.waypoints_for(models, s, SMALL)
    assert close(SP.support_clearance(geo, w, cl, jit=True), SP.support_clearance(geo, w, cl))


def test_generation_is_the_same_with_either_kernels(can):
    """The same seed gives the same ranked candidates and selection with the compiled kernels as with numpy, on
    one thread and on two."""
    models, cloud = can
    ref = GN.generate(models, cloud, np.random.default_rng(4), params("numpy"), n_select=5)
    for threads in (1, 2):
        g = GN.generate(models, cloud, np.random.default_rng(4), G.GMParams(**{**params("jit").__dict__,
                        "threads": threads}), n_select=5)  # fmt: skip
        assert len(g) == len(ref) > 5
        assert close(g.log_likelihood, ref.log_likelihood) and close(g.waypoints, ref.waypoints)
        assert np.array_equal(g.selection_stage, ref.selection_stage)


def test_kernels_config_errors_name_the_key():
    assert validate_config({})["grasping"]["gm"]["kernels"] == G.GMParams().kernels == "jit"
    with pytest.raises(ConfigError, match=r"grasping\.gm\.kernels"):
        validate_config({"grasping": {"gm": {"kernels": "fortran"}}})
    with pytest.raises(ValueError, match="kernels"):
        OBJ.Objective([], None, None, None, G.GMParams(kernels="fortran"), None)
