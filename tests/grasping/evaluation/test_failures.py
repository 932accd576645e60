"""pipeline.grasping.evaluation.failures: the failure split per class and type, known answers on constructed
rollout tables (with the closing's columns, and older tables without them)."""

import numpy as np
import pandas as pd
import pytest

from pipeline.grasping.evaluation import failures as FL

NEED = 0.9


def rows(scene, cls, gt, spec):
    """spec: (outcome, table, contacts_close, lift_end_gain, close_push, ended) per rollout."""
    out = []
    for i, (outcome, table, cc, gain, push, ended) in enumerate(spec):
        out.append({"scene_id": scene, "candidate_id": i, "class_name": cls, "grasp_type": gt, "outcome": outcome,
                    "success": outcome == "success", "counted": not table, "table_collision": table,
                    "start_contact": False, "contacts_close": cc, "lift_end_gain_m": gain, "close_push_m": push,
                    "lift_gain_m": gain, "ended": ended})  # fmt: skip
    return out


@pytest.fixture
def sources():
    gm = pd.DataFrame(
        rows("s1", "cup", "rim", [("success", False, 3, 0.98, 0.002, ""),
                                  ("failure", False, 0, 0.0, 0.03, "empty_hand"),  # pushed, never touched
                                  ("failure", False, 2, 0.1, 0.02, "not_lifted"),  # pushed, slid in the lift
                                  ("failure", True, 2, 0.98, 0.0, "")])  # table contact: ignored
        + rows("s2", "cup", "tripod", [("failure", False, 1, 0.95, 0.001, "lost_in_hold"),
                                       ("dropped", False, 1, np.nan, 0.005, "not_lifted")])
        + rows("s3", "can", "rim", [("failure", False, 0, 0.0, 0.0, "empty_hand")])  # a scene random lacks
    )  # fmt: skip
    rnd = pd.DataFrame(rows("s1", "cup", "rim", [("success", False, 2, 0.97, 0.0, "")])
                       + rows("s2", "cup", "rim", [("failure", False, 0, 0.0, 0.0, "empty_hand")]))  # fmt: skip
    return {"gm": gm, "random": rnd}


def pick(t, source, cls, gt):
    r = t[(t.source == source) & (t.class_name == cls) & (t.grasp_type == gt)]
    assert len(r) == 1
    return r.iloc[0]


def test_reasons_follow_the_phases(sources):
    why = FL.failure_reason(sources["gm"], NEED)
    assert list(why) == ["success", "no_contact", "slipped_in_lift", "ignored", "lost_in_hold", "off_table",
                         "no_contact"]  # fmt: skip


def test_counts_shares_oracle_and_push_known_answers(sources):
    t = FL.failure_table(sources, NEED)
    assert "can" not in set(t.class_name)  # s3: only GM executed it
    cup = pick(t, "gm", "cup", FL.ALL)
    assert (cup.executed, cup.table_contact, cup.counted, cup.successes, cup.failures) == (6, 1, 5, 1, 4)
    assert cup.success == pytest.approx(0.2) and cup.success_lo < 0.2 < cup.success_hi
    assert cup.table_contact_share == pytest.approx(1 / 6)
    assert [cup[f] for f in FL.FAILURES] == [1, 1, 1, 1]
    assert cup.no_contact_share == pytest.approx(0.25) and cup.pushed == 2 and cup.pushed_share == pytest.approx(0.5)
    assert (cup.oracle_scenes, cup.oracle) == (2, 0.5)  # s1 has a success, s2 none
    rim = pick(t, "gm", "cup", "rim")
    assert (rim.counted, rim.successes, rim.oracle) == (3, 1, 1.0)
    assert pick(t, "gm", FL.ALL, "tripod").failures == 2
    r = pick(t, "random", "Total", FL.ALL)
    assert (r.counted, r.successes, r.no_contact, r.oracle_scenes, r.oracle) == (2, 1, 1, 2, 0.5)


def test_older_tables_derive_the_split_from_ended(sources):
    old = sources["gm"].drop(columns=["contacts_close", "lift_end_gain_m", "close_push_m"])
    old.loc[0, "lift_gain_m"] = 0.5  # a success still counts as one, whatever the height column says
    assert list(FL.failure_reason(old, NEED)) == list(FL.failure_reason(sources["gm"], NEED))
    t = FL.failure_table({"gm": old}, NEED)
    assert np.isnan(pick(t, "gm", "Total", FL.ALL).pushed)


def test_markdown_views_and_figure(sources):
    t = FL.failure_table(sources, NEED)
    thesis = pd.DataFrame({"class_name": ["cup"], "thesis_average": [0.447], "thesis_top": [0.599]})
    v = FL.markdown_views(t, thesis)
    assert list(v) == ["per class", "per grasp type", "per class and type"]
    cup = v["per class"][(v["per class"].class_name == "cup") & (v["per class"].source == "gm")].iloc[0]
    assert cup["n"] == "1/5" and cup["no contact %"] == "25" and cup["thesis avg / top %"] == "45 / 60"
    assert v["per class"].class_name.iloc[-1] == "Total"
    import matplotlib.pyplot as plt

    plt.close(FL.figure(t))
