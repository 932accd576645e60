"""The demonstrator's re-placement test (pipeline.grasping.generative.demo_robustness and the preference of
demonstration.search): known answers with a stub executor, the preference order, the config keys."""

import math
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np
import pandas as pd
import pytest

from pipeline.config import validate_config
from pipeline.core.config import ConfigError
from pipeline.grasping.generative import demo_robustness as RP
from pipeline.grasping.generative import demonstration as DEMO
from pipeline.sim import catalog as CAT
from pipeline.sim import hand as H
from pipeline.sim import rollout as R


class StubExecutor:
    """Succeeds where the wrist's first waypoint lies within `reach` of x = 0.1 (the grasp's tolerance)."""

    def __init__(self, reach):
        self.reach = reach

    def run(self, scene, waypoints, close_ctrl, timing, base_state=None, **kw):
        w = np.asarray(waypoints).reshape(-1, R.NWAYPOINTS, H.NWAYPOINT)
        assert np.asarray(close_ctrl).shape == (len(w), H.NCTRL)
        ok = np.abs(w[:, 0, H.POS][:, 0] - 0.1) <= self.reach
        return R.RolloutResult(pd.DataFrame({"outcome": np.where(ok, "success", "failure")}), None, None, 0.002)


def grasp(x=0.1):
    w = np.zeros((R.NWAYPOINTS, H.NWAYPOINT))
    w[:, H.POS] = [x, 0.0, 0.05]
    w[:, H.QUAT] = [1.0, 0.0, 0.0, 0.0]
    return w


def test_noise_success_is_per_grasp_over_the_same_trials():
    dxy = np.array([[0.0, 0.0], [0.004, 0.0], [-0.004, 0.0], [0.0, 0.003]])
    dyaw = np.zeros(4)
    # grasp 0 sits at the middle of its tolerance, grasp 1 at its edge (fails when the object comes 4 mm closer)
    w, c = np.stack([grasp(0.1), grasp(0.103)]), np.zeros((2, H.NCTRL))
    share = RP.noise_success(StubExecutor(0.0045), None, None, np.zeros(3), w, c, R.Timing(), dxy, dyaw)
    assert share == pytest.approx([1.0, 0.75])
    assert RP.noise_success(
        StubExecutor(0.0), None, None, np.zeros(3), w, c, R.Timing(), dxy[:0], dyaw[:0]
    ).tolist() == [
        1.0,
        1.0,
    ]  # no trials: every grasp counts as robust, the score alone picks


def test_noise_draw_is_seeded_and_in_range():
    a = RP.draw_noise(np.random.default_rng(3), 100, 0.005, 5.0)
    b = RP.draw_noise(np.random.default_rng(3), 100, 0.005, 5.0)
    assert (a[0] == b[0]).all() and (np.abs(a[0]) <= 0.005).all() and (np.abs(a[1]) <= math.radians(5)).all()


def test_preference_robust_first_then_stable():
    cfg = DEMO.DemoConfig(robust_need=0.9)
    p = DEMO.preference
    assert p(0.95, 9.0, cfg) > p(0.85, 3.0, cfg)  # robust beats a more stable grasp that is not
    assert p(1.0, 5.0, cfg) > p(0.92, 6.0, cfg)  # both robust enough: the more stable
    assert p(0.92, 5.0, cfg) > p(1.0, 6.0, cfg)  # ... a higher share above the need does not count
    assert p(0.8, 9.0, cfg) > p(0.6, 3.0, cfg)  # neither: the more robust
    assert DEMO.robust_enough({"robust_success": 0.9}, cfg) and not DEMO.robust_enough(None, cfg)


def test_robust_config_keys_are_validated_by_name():
    d = validate_config({})["grasping"]["demonstrate"]
    cfg = DEMO.DemoConfig.from_config(d)
    assert (cfg.robust_trials, cfg.robust_need) == (d["robust_trials"], d["robust_need"])
    with pytest.raises(ConfigError, match=r"grasping\.demonstrate\.robust_need"):
        validate_config({"grasping": {"demonstrate": {"robust_need": 1.5}}})
    with pytest.raises(ConfigError, match=r"grasping\.demonstrate\.robust_trials"):
        validate_config({"grasping": {"demonstrate": {"robust_trials": -1}}})


def test_search_keeps_the_preferred_tested_grasp(tmp_path, monkeypatch):
    """On the primitive can (real search, the re-placement shares stubbed so that the most stable tested grasp is
    the less robust one): the recorded demonstration is the robust one, with its share; at most
    `robust_candidates` grasps of a batch are tested, only qualifying ones."""
    catalog = CAT.write_primitive_objects(tmp_path)
    asked = []

    def shares(ex, scene, base, centre, w, c, timing, dxy, dyaw):
        asked.append(len(w))
        return np.linspace(0.5, 1.0, len(w))  # the most stable first: the least robust

    monkeypatch.setattr(DEMO.RP, "noise_success", shares)
    for k in (2, 1):
        asked.clear()
        cfg = DEMO.DemoConfig(max_tries=8, batch=8, objects_per_type=1, robust_trials=3, robust_candidates=k)
        res = DEMO.demonstrate(catalog, 7, cfg, types=["power_wrap"])
        d, att = res.demos.iloc[0], res.attempts
        tested = att[att.robust_success.notna()].sort_values("score")
        assert d.found and asked == [k] and len(tested) == k and tested.qualified.all()
        assert (d.robust_success, d.score) == (tested.robust_success.iloc[-1], tested.score.iloc[-1])
        assert np.allclose(d.params, tested[list(DEMO.PARAMS)].iloc[-1].to_numpy(float))
