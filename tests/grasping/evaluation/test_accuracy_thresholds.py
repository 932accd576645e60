"""The accuracy beside 0.5 (pipeline.grasping.evaluation.simulated, diagnostics): the prior-shifted Bayes threshold
of a balanced-trained network (Saerens et al. 2002), the validation-chosen threshold and the majority-class rate."""

import numpy as np
import pandas as pd
import pytest

from pipeline.grasping.evaluation import diagnostics as D
from pipeline.grasping.evaluation import simulated as SE


def balanced(label: np.ndarray) -> np.ndarray:
    """build_dataset's `weight` balancing: w = N / (2 N_c)."""
    counts = np.bincount(label, minlength=2)
    return len(label) / (2.0 * counts[label])


def test_prior_threshold_is_the_shifted_logit():
    y = np.r_[np.ones(25, int), np.zeros(75, int)]  # 25 % successes
    assert SE.prior_threshold(y, balanced(y)) == pytest.approx(0.75)  # balanced: 1 - rate
    assert SE.prior_threshold(y) == pytest.approx(0.5)  # trained at the data's prior: nothing to shift
    assert SE.prior_threshold(np.ones(4, int)) == 0.5  # one class: no prior
    # p >= threshold is exactly the logit shifted by logit(rate) - logit(0.5) crossing 0
    p = np.random.default_rng(0).random(1000)
    shifted = np.log(p / (1 - p)) + np.log(0.25 / 0.75)
    assert np.array_equal(p >= SE.prior_threshold(y, balanced(y)), shifted >= 0)


def test_val_threshold_maximises_accuracy():
    rng = np.random.default_rng(1)
    y = rng.random(200) < 0.3
    p = np.clip(0.3 * y + rng.random(200) * 0.7, 0, 1)
    t = SE.val_threshold(y, p)
    best = max(((p >= c) == y).mean() for c in np.r_[p, 2.0])  # every distinct cut, and "never success"
    assert ((p >= t) == y).mean() == pytest.approx(best)
    assert SE.val_threshold([0, 0, 1], [0.1, 0.2, 0.9]) == pytest.approx(0.55)  # midpoint of the separating gap
    assert ((np.array([0.2, 0.4]) >= SE.val_threshold([0, 0], [0.2, 0.4])) == 0).all()  # all failures


def test_confusions_and_seed_metrics_report_the_thresholds():
    test = pd.DataFrame({"scene_id": ["a"] * 4 + ["b"] * 4, "candidate_id": list(range(4)) * 2,
                         "label": [1, 0, 0, 0, 1, 0, 0, 1]})  # fmt: skip
    p = np.array([0.9, 0.6, 0.55, 0.1, 0.8, 0.7, 0.2, 0.65])
    pred = {"em1": test[["scene_id", "candidate_id"]].assign(p_success=p)}
    c = SE.confusions(test, pred, 0.5, thresholds={"prior": {"em1": 0.75}, "val": {"em1": 0.62}}).iloc[0]
    assert c["majority"] == pytest.approx(5 / 8)
    assert c["accuracy"] == pytest.approx(5 / 8)  # 0.5: the failures at 0.6, 0.55, 0.7 called successes
    assert c["accuracy_prior"] == pytest.approx(7 / 8) and c["threshold_prior"] == 0.75  # only 0.65 missed
    assert c["accuracy_val"] == pytest.approx(7 / 8)  # only 0.7 wrong
    # per seed its own threshold; the spread carries the extra columns
    per = D.seed_metrics(test, {0: pred, 1: pred}, 0.5, {"prior": {0: {"em1": 0.75}, 1: {"em1": 0.95}}})
    assert per["accuracy_prior"].tolist() == pytest.approx([7 / 8, 5 / 8])
    assert D.seed_spread(per)["accuracy_prior_mean"].iloc[0] == pytest.approx(6 / 8)
    assert "prior-shifted accuracy %" in " ".join(D.seed_markdown(D.seed_spread(per)).columns)


def test_thresholds_come_from_the_training_part_and_validation():
    train = pd.DataFrame({"part": ["train"] * 4 + ["val"] * 4, "label": [1, 0, 0, 0, 1, 1, 1, 0]})
    train["weight"] = np.r_[balanced(train["label"].to_numpy()[:4]), np.ones(4)]
    val = pd.DataFrame({"label": [0, 0, 1], "p_success": [0.1, 0.2, 0.9]})
    t = SE.accuracy_thresholds(train, {"em1": val})
    assert t["prior"]["em1"] == pytest.approx(0.75)  # the `train` rows only: 1 of 4
    assert t["val"]["em1"] == pytest.approx(0.55)
    # subsampled to 50 % successes, neither part shows the data's prior: no thresholds beside 0.5
    assert SE.accuracy_thresholds(train, {"em1": val}, "subsample") == {}


def test_the_report_notes_the_prior_shifted_accuracy(tmp_path):
    from pipeline.reporting import report as REPORT

    test = pd.DataFrame({"scene_id": ["a"] * 4, "candidate_id": range(4), "label": [1, 0, 0, 0]})
    pred = {"em1": test[["scene_id", "candidate_id"]].assign(p_success=[0.9, 0.6, 0.55, 0.1])}
    conf = SE.confusions(test, pred, 0.5, thresholds={"prior": {"em1": 0.75}})
    (tmp_path / "grasping/evaluation").mkdir(parents=True)
    conf.to_parquet(tmp_path / "grasping/evaluation/confusion.parquet")
    note = next(f.note for f in REPORT.check_simulated(tmp_path) if f.claim.startswith("GEA1 success-prediction"))
    assert "no better than predicting failure everywhere (75.0 %)" in note  # 50 % at 0.5
    assert "prior-shifted threshold 0.75: 100.0 %" in note
