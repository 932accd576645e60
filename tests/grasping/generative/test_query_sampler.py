"""Eq. 5.7's Monte Carlo draw of the query kernels (`grasping.gm.query_sampler`): the compiled pass
(`jit_transfer.draw_link`, the default) against the loop over numpy's stream (`transfer._draw_stream`, the
reference).  The two draw different samples of the same distribution, so the tests compare what must be equal
(which members get kernels, their bandwidth doublings, the normalisation) exactly, and the kernels' distribution
statistically."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from scipy import stats  # noqa: E402

from pipeline.core.config import ConfigError, validate_config  # noqa: E402
from pipeline.grasping.generative import hand_geometry as HG  # noqa: E402
from pipeline.grasping.generative import jit_transfer as JX  # noqa: E402
from pipeline.grasping.generative import model as G  # noqa: E402
from pipeline.grasping.generative import transfer as XFER  # noqa: E402
from tests.helpers import gm as GMH  # noqa: E402

P = G.GMParams(query_kernels=2000)


@pytest.fixture(scope="module")
def can(executor):
    return GMH.can_models_and_larger_cloud(executor, n_views=2)


def densities(models, cloud, sampler: str, seed: int):
    params = G.GMParams(**{**P.__dict__, "query_sampler": sampler})
    return XFER.build_query_densities(models, cloud, np.random.default_rng(seed), params, HG.hand_geometry())


def test_compiled_draw_matches_the_stream_draws_distribution(can):
    """On the transfer from a can to a 10 % larger one: the same members get kernels, with the same counts,
    doublings and per-model normalisation; each (model, link)'s kernels lie in the same place (mean within 5 mm:
    one draw's mean moves by 2-3 mm from seed to seed with either sampler; spread within 15 %), and their
    positions are indistinguishable by two-sample KS tests along each axis."""
    models, cloud = can
    a, b = densities(models, cloud, "compiled", 0), densities(models, cloud, "stream", 0)
    assert [x.link for x in a.links] == [x.link for x in b.links] and len(a.links) >= 5
    pvalues = []
    for la, lb in zip(a.links, b.links):
        assert np.array_equal(la.count, lb.count) and np.array_equal(la.log_penalty, lb.log_penalty)
        for m in np.flatnonzero(la.count):
            sa, sb = slice(la.start[m], la.stop[m]), slice(lb.start[m], lb.stop[m])
            assert np.isclose(la.weight[sa].sum(), 1.0) and np.isclose(lb.weight[sb].sum(), 1.0)
            pa, pb = la.pos[sa], lb.pos[sb]
            assert np.linalg.norm(pa.mean(axis=0) - pb.mean(axis=0)) < 0.005
            assert np.isclose(np.linalg.norm(pa.std(axis=0)), np.linalg.norm(pb.std(axis=0)), rtol=0.15)
            pvalues += [stats.ks_2samp(pa[:, i], pb[:, i]).pvalue for i in range(3)]
    assert min(pvalues) > 1e-3 / len(pvalues)  # Bonferroni over the (model, link) pairs
    # a different sample, not a copy of the stream's
    assert not np.allclose(a.links[0].pos, b.links[0].pos)


def test_compiled_draw_is_deterministic_per_seed(can):
    models, cloud = can
    a, b, c = (densities(models, cloud, "compiled", s) for s in (3, 3, 4))
    assert all(np.array_equal(x.pos, y.pos) and np.array_equal(x.weight, y.weight) for x, y in zip(a.links, b.links))
    assert not np.array_equal(a.links[0].pos, c.links[0].pos)


def member_far_away(doublings_allowed: int):
    """One member whose features all sit at (100, 100) on a cloud whose features are (0, 0) with bandwidth 1:
    its cut-off of 5 bandwidths reaches the cloud after 5 doublings (5 x 2^4 = 80 < 100 <= 5 x 2^5 = 160)."""
    feats = np.zeros((50, 2))
    kf = np.full((6, 2), 100.0)
    kw = np.full(6, 1 / 6)
    seg, sizes, bw = np.array([0, 6]), np.array([6]), np.ones((1, 2))
    params = G.GMParams(query_kernels=40, bandwidth_doublings=doublings_allowed)
    return feats, kf, kw, seg, sizes, bw, params


@pytest.mark.parametrize("allowed", [10, 3])
def test_bandwidth_doublings_known_answer(allowed):
    """Both samplers double the bandwidth exactly until the cloud is within reach (5 doublings), and a member
    that is not reached within `bandwidth_doublings` keeps no kernels."""
    feats, kf, kw, seg, sizes, bw, p = member_far_away(allowed)
    pt, _, w, d = JX.draw_link(7, feats, kf, kw, seg, sizes, bw, p.query_kernels, p.match_proposals,
                               p.match_cutoff, p.match_retries, p.bandwidth_doublings)  # fmt: skip
    pt_s, _, w_s, d_s = XFER._draw_stream(feats, kf, kw, seg, sizes, bw, np.random.default_rng(7), p)
    assert d[0] == d_s[0] == min(5, allowed)
    if allowed >= 5:
        assert (w > 0).all() and (w_s > 0).all() and np.allclose(w, w_s)  # every kernel matches equally well
    else:
        assert not w.any() and not w_s.any()


def test_query_sampler_config_errors_name_the_key():
    assert validate_config({})["grasping"]["gm"]["query_sampler"] == G.GMParams().query_sampler == "compiled"
    with pytest.raises(ConfigError, match=r"grasping\.gm\.query_sampler"):
        validate_config({"grasping": {"gm": {"query_sampler": "fortran"}}})
