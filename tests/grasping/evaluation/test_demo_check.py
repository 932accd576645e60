"""pipeline.grasping.evaluation.demo_check: the inverse pose transform of the waypoints and the per-demonstration
table, known answers (the re-execution itself is the executor's, tested in tests/sim)."""

import math

import numpy as np
import pandas as pd
import pytest

from pipeline.config import validate_config
from pipeline.core import transforms as T
from pipeline.core.config import ConfigError
from pipeline.grasping.evaluation import demo_check as DC
from pipeline.grasping.evaluation import failures as FL
from pipeline.sim import hand as H


def waypoints():
    w = np.zeros((10, H.NWAYPOINT))
    w[:, H.CTRL] = 0.3
    w[:, H.POS] = [0.1, 0.0, 0.05]
    w[:, H.QUAT] = [1.0, 0.0, 0.0, 0.0]
    return w


def test_waypoints_move_by_the_inverse_of_the_object_motion():
    centre = np.array([0.0, 0.0, 0.0])
    out = DC.perturb_waypoints(waypoints(), centre, np.array([[0.0, 0.0], [0.01, 0.0], [0.0, 0.0]]),
                               np.array([0.0, 0.0, math.pi / 2]))  # fmt: skip
    assert out.shape == (3, 10, H.NWAYPOINT)
    assert out[0] == pytest.approx(waypoints())  # no noise: the demonstration itself
    assert out[1, 0, H.POS] == pytest.approx([0.09, 0.0, 0.05])  # the object 1 cm closer along x
    # the object turned +90 deg about z: the hand, seen from the object, turned -90 deg
    assert out[2, 0, H.POS] == pytest.approx([0.0, -0.1, 0.05], abs=1e-12)
    assert out[2, 0, H.QUAT] == pytest.approx(T.yaw_quat(-math.pi / 2))
    assert (out[..., H.CTRL] == 0.3).all()


def test_noise_stays_in_its_ranges_and_is_seeded():
    a = DC.draw_noise(np.random.default_rng(1), 200, 0.005, 5.0)
    b = DC.draw_noise(np.random.default_rng(1), 200, 0.005, 5.0)
    assert (a[0] == b[0]).all() and (np.abs(a[0]) <= 0.005).all() and np.abs(a[0]).max() > 0.004
    assert (np.abs(a[1]) <= math.radians(5)).all() and np.abs(a[1]).max() > math.radians(4)


def trial(i, outcome, table=False, cc=2, gain=0.95):
    return {"grasp_type": "rim", "object_id": "bowl_02", "trial": i, "outcome": outcome, "success": outcome == "success",
            "table_collision": table, "start_contact": False, "contacts_close": cc, "lift_end_gain_m": gain,
            "close_push_m": 0.001 * i, "lift_gain_m": gain, "ended": ""}  # fmt: skip


def test_table_counts_successes_clean_and_reasons():
    t = pd.DataFrame([trial(0, "success"), trial(1, "success"), trial(2, "success", table=True),
                      trial(3, "failure", cc=0, gain=0.0), trial(4, "failure", gain=0.2),
                      trial(5, "failure", table=True, gain=0.2)])  # fmt: skip
    r = DC.check_table(t, 0.9).iloc[0]
    assert r.nominal_success and (r.trials, r.successes, r.clean_successes, r.table_contact) == (5, 2, 1, 2)
    assert r.success == pytest.approx(0.4) and r.success_lo < 0.4 < r.success_hi
    # a table-contact failure counts by what happened to the object
    assert (r.no_contact, r.slipped_in_lift, r.lost_in_hold, r.off_table) == (1, 2, 0, 0)
    assert r.median_close_push_mm == pytest.approx(3.0)
    md = DC.markdown_view(pd.DataFrame([r]), 0.9).iloc[0]
    assert md["success n"] == "2/5" and md[">= 90 %"] == "NO" and md["failures"] == "no contact 1, slipped in lift 2"


def test_config_errors_name_the_key():
    assert validate_config({})["grasping"]["demo_check"]["trials"] == 20
    with pytest.raises(ConfigError, match=r"grasping\.demo_check\.pos_noise_m"):
        validate_config({"grasping": {"demo_check": {"pos_noise_m": -0.001}}})
    with pytest.raises(ConfigError, match=r"grasping\.demo_check"):
        validate_config({"grasping": {"demo_check": {"trails": 20}}})


def test_recorded_facts_check_the_type_of_each_demonstration():
    demos = pd.DataFrame({"found": [True, True, False], "grasp_type": ["pinch", "pinch", "rim"],
                          "object_id": ["box_05", "box_06", None],
                          "contact_links": [["thdistal", "ffdistal", "ffdistal"], ["palm", "ffdistal"], None],
                          "robust_success": [1.0, 0.5, None]})  # fmt: skip
    f = DC.recorded_facts(demos)
    assert f.type_contacts.tolist() == [True, False]  # the second pinch has no thumb: not a pinch
    assert f.grip_links.tolist() == ["ffdistal thdistal", "ffdistal palm"] and f.search_robust.tolist() == [1.0, 0.5]
    assert DC.recorded_facts(demos.drop(columns="robust_success")).search_robust.isna().all()  # older tables
    row = pd.Series({"grasp_type": "pinch", "object_id": "box_05", "nominal_success": True, "successes": 19,
                     "trials": 20, "success": 0.95, "success_lo": 0.76, "success_hi": 0.99, "clean_successes": 19,
                     "table_contact": 0, "median_close_push_mm": 1.0, "type_contacts": False, "search_robust": 1.0,
                     **{k: 0 for k in FL.FAILURES}})  # fmt: skip
    md = DC.markdown_view(pd.DataFrame([row]), 0.9).iloc[0]
    assert md["type's contacts"] == "NO" and md["search share"] == "100 %"
