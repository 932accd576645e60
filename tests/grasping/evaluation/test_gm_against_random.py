"""The Table 5.2 counterpart (pipeline.grasping.evaluation.generative): known counts give known rates and Wilson intervals;
table collisions and contact at waypoint 0 are left out; the top-ranked grasp is the best-ranked counted one."""

import math

import numpy as np
import pandas as pd
import pytest

from pipeline.grasping.evaluation import generative as GE
from pipeline.reporting import thesis_values as TV


def _source(spec, ranked=True):
    """spec: {scene_id: (class, [(outcome, table_collision, start_contact), ...] in candidate order)}; ranks are
    the reverse of candidate order when `ranked` (so the best rank is the last candidate)."""
    rows, cands = [], []
    for sid, (cls, grasps) in spec.items():
        for i, (outcome, coll, start) in enumerate(grasps):
            rows.append({"scene_id": sid, "candidate_id": i, "class_name": cls, "outcome": outcome,
                         "table_collision": coll, "start_contact": start})  # fmt: skip
            cands.append({"scene_id": sid, "candidate_id": i, **({"rank": len(grasps) - 1 - i} if ranked else {})})
    return pd.DataFrame(rows), pd.DataFrame(cands)


S, F = ("success", False, False), ("failure", False, False)
COLL_S = ("success", True, False)  # a success that touched the table: ignored
START_S = ("success", False, True)  # a success that started in contact: ignored
UNSTABLE = ("unstable", False, False)

GM = {
    "a": ("can", [F, S, COLL_S, F]),  # counted 3 (1 success); best-ranked counted: index 3 (failure)
    "b": ("can", [S, F, START_S, S]),  # counted 3 (2 successes); best-ranked counted: index 3 (success)
    "c": ("box", [F, UNSTABLE, F, COLL_S]),  # counted 2 (0); best-ranked counted: index 2 (failure)
}
RANDOM = {
    "a": ("can", [S, F, F, F]),  # top = first: success
    "b": ("can", [COLL_S, F, F, F]),  # first ignored: top = index 1, failure
    "c": ("box", [F, F, F, S]),
}


@pytest.fixture(scope="module")
def table():
    return GE.evaluate({"gm": _source(GM), "random": _source(RANDOM, ranked=False)}).set_index("class_name")


def test_known_counts_give_known_rates(table):
    can, box, total = table.loc["can"], table.loc["box"], table.loc["Total"]
    assert (can.gm_counted, can.gm_successes, can.gm_ignored) == (6, 3, 2)
    assert can.gm_average == pytest.approx(0.5)
    assert (can.gm_top_scenes, can.gm_top_successes) == (2, 1)
    assert (box.gm_counted, box.gm_successes, box.gm_ignored) == (2, 0, 2)
    assert (total.gm_counted, total.gm_successes) == (8, 3)
    assert (total.gm_top_scenes, total.gm_top_successes) == (3, 1)
    assert (total.random_counted, total.random_successes) == (11, 2)
    assert (can.random_top_scenes, can.random_top_successes) == (2, 1)
    assert (box.random_top_successes, total.random_top_successes) == (0, 1)
    assert total.scenes == 3 and can.scenes == 2


def test_wilson_intervals_are_the_known_values(table):
    # Wilson 95 %: 3 / 8 -> (0.1368, 0.6942); 1 / 3 -> (0.0615, 0.7923); 0 / 2 -> (0, 0.6576)
    total, box = table.loc["Total"], table.loc["box"]
    assert (total.gm_average_lo, total.gm_average_hi) == pytest.approx((0.13684, 0.69425), abs=1e-4)
    assert (total.gm_top_lo, total.gm_top_hi) == pytest.approx((0.06149, 0.79234), abs=1e-4)
    assert (box.gm_average_lo, box.gm_average_hi) == pytest.approx((0.0, 0.65762), abs=1e-4)
    z = 1.959963984540054  # by hand, for 3 / 8
    n, p = 8, 3 / 8
    centre, half = (p + z * z / (2 * n)), z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    assert total.gm_average_lo == pytest.approx((centre - half) / (1 + z * z / n))


def test_collisions_never_count(table):
    ex = GE.executed(*_source(GM))
    assert not ex.loc[ex.table_collision | ex.start_contact | (ex.outcome == "unstable"), "counted"].any()
    # a rollout table with the simulator's own `counted` column is taken as it is
    r, c = _source(GM)
    r["counted"] = True
    assert GE.executed(r, c)["counted"].all()


def test_thesis_values_beside_and_empty_classes():
    assert TV.TABLE_5_2["Total"] == (45.8, 63.2) and len(TV.TABLE_5_2) == 21
    t = GE.evaluate({"gm": _source({"x": ("can", [COLL_S])})}, thesis=TV.table_5_2()).set_index("class_name")
    assert t.loc["can", "gm_counted"] == 0 and np.isnan(t.loc["can", "gm_average"])
    assert t.loc["can", "thesis_top"] == pytest.approx(0.926)
    assert "gm average % (95 % CI)" in GE.markdown_view(t.reset_index(), ("gm",)).columns


def test_same_scenes_only():
    extra = {**RANDOM, "d": ("ball", [S])}
    t = GE.evaluate({"gm": _source(GM), "random": _source(extra, ranked=False)}).set_index("class_name")
    assert "ball" not in t.index and t.loc["Total", "random_counted"] == 11
