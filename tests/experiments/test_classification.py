"""Tests for the classification protocol and the three baselines (Section 3.5, Chapter 6)."""

import numpy as np
import pandas as pd
import pytest

from pipeline.experiments.classification import Inputs, compare, hog_descriptor, hog_features, summarise, table_view
from pipeline.experiments.splits import seeded_splits

HOG = dict(
    win_size=28,
    block_size=14,
    block_stride=7,
    cell_size=7,
    nbins=9,
    deriv_aperture=1,
    win_sigma=-1.0,
    histogram_norm_type=0,
    l2_hys_threshold=0.2,
    gamma_correction=False,
    nlevels=64,
    signed_gradient=False,
)
CNN = dict(channels=[4, 8], hidden=16, epochs=6, batch_size=16, lr=0.01, weight_decay=0.0)


def bars(n_per_class: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Two classes anyone can separate: a horizontal vs a vertical bar, jittered in position."""
    rng = np.random.default_rng(seed)
    imgs, labels = [], []
    for c in (0, 1):
        for _ in range(n_per_class):
            img = np.zeros((28, 28), np.uint8)
            a, b = rng.integers(6, 20, size=2)
            if c == 0:
                img[a : a + 3, 4:24] = 255
            else:
                img[4:24, b : b + 3] = 255
            imgs.append(img)
            labels.append(c)
    return np.stack(imgs), np.array(labels)


def test_splits_are_stratified_disjoint_and_seeded():
    split = np.array(["train"] * 40 + ["test"] * 20)
    labels = np.tile([0, 1, 2, 3], 15)
    s1 = seeded_splits(split, labels, 3, 0.5, 0.5, seed=7)
    s2 = seeded_splits(split, labels, 3, 0.5, 0.5, seed=7)
    for (a, b), (c, d) in zip(s1, s2):
        np.testing.assert_array_equal(a, c)
        np.testing.assert_array_equal(b, d)
        assert set(a) <= set(range(40)) and set(b) <= set(range(40, 60))
        assert np.all(np.bincount(labels[a]) == 5)
    assert not np.array_equal(s1[0][0], s1[1][0])
    # a repeat does not depend on how many others run
    np.testing.assert_array_equal(seeded_splits(split, labels, 1, 0.5, 0.5, seed=7)[0][0], s1[0][0])


def test_hog_passes_every_argument_and_matches_cell_layout():
    hog = hog_descriptor(HOG)
    # 3 x 3 blocks of 2 x 2 cells x 9 bins
    assert hog.getDescriptorSize() == 3 * 3 * 4 * 9
    assert hog.gammaCorrection is False and hog.signedGradient is False
    imgs, _ = bars(2)
    f = hog_features(imgs, HOG)
    assert f.shape == (4, 324) and np.isfinite(f).all()
    # resizing path: a 56 x 56 image gives the same length
    assert hog_features(np.zeros((1, 56, 56), np.uint8), HOG).shape == (1, 324)


@pytest.mark.parametrize("methods", [["pixels_knn", "hog_svm", "cnn", "chop"]])
def test_every_method_separates_bars(methods):
    imgs, labels = bars(30)
    split = np.where(np.arange(60) % 3 == 0, "test", "train")
    # a "CHOP" feature stand-in: row and column ink profiles
    feats = np.concatenate([imgs.mean(axis=1), imgs.mean(axis=2)], axis=1)
    params = dict(
        methods=methods,
        repeats=2,
        train_fraction=0.8,
        test_fraction=1.0,
        classifier="linear_svm",
        C=1.0,
        knn_k=1,
        hog=HOG,
        hog_solver="liblinear",
        cnn=CNN,
    )
    # The median over three seeds: one seed's draw of the training rows (and the CNN's trajectory) can sit at the
    # bound (measured, seeds 0-4: chop 1, 1, 1, 1, 0.875; cnn 0.975, 0.975, 1, 1, 0.9; HOG and pixels 1.0 each).
    runs = [compare("bars", Inputs(imgs, labels, split, feats), params, seed=s) for s in (3, 0, 1)]
    res = runs[0]
    assert len(res) == 2 * len(methods)
    assert (res.groupby("method").n_test.first() == 20).all()
    acc = pd.concat([r.groupby("method").accuracy.mean() for r in runs], axis=1).median(axis=1)
    assert (acc >= 0.9).all(), acc
    summary = summarise(res)
    assert set(summary.method) == set(methods) and (summary.repeats == 2).all()
    view = table_view(summary)
    assert list(view.method) == ["chop", "pixels_knn", "hog_svm", "cnn"]
    assert "±" in view["bars"].iloc[0]
    # "chop" classifies the features it is handed, not the images: features without the class are back at chance
    noise = np.random.default_rng(0).normal(size=feats.shape)
    blind = compare("bars", Inputs(imgs, labels, split, noise), {**params, "methods": ["chop"]}, seed=3)
    assert blind.accuracy.mean() < 0.75 <= acc["chop"], blind.accuracy.tolist()


def _weights(net) -> list[np.ndarray]:
    return [t.detach().numpy().copy() for t in net.state_dict().values()]


def test_cnn_weights_depend_on_the_seed_not_on_the_ambient_thread_count():
    import torch

    from pipeline.experiments.cnn import cnn_predict, cnn_train

    imgs, labels = bars(10)
    before = torch.get_num_threads()
    try:
        torch.set_num_threads(1)
        ref, classes = cnn_train(imgs, labels, CNN, seed=11, threads=1)
        torch.set_num_threads(2)  # what a job with more cores leaves behind: the call pins its own count
        again, _ = cnn_train(imgs, labels, CNN, seed=11, threads=1)
        two, _ = cnn_train(imgs, labels, CNN, seed=11, threads=2)
        other, _ = cnn_train(imgs, labels, CNN, seed=12, threads=1)
    finally:
        torch.set_num_threads(before)
    w, w_again, w_two, w_other = map(_weights, (ref, again, two, other))
    assert all(np.array_equal(a, b) for a, b in zip(w, w_again))  # bitwise: same seed, same pinned threads
    # 2 threads reorder float reductions: equal up to rounding (measured 1e-7), which is why compare() pins 1
    assert max(float(np.abs(a - b).max()) for a, b in zip(w, w_two)) < 1e-4
    assert max(float(np.abs(a - b).max()) for a, b in zip(w, w_other)) > 1e-2  # the seed does matter
    np.testing.assert_array_equal(cnn_predict(ref, classes, imgs), cnn_predict(two, classes, imgs))


def test_chop_requires_features():
    imgs, labels = bars(4)
    split = np.array(["train", "test"] * 4)
    params = dict(
        methods=["chop"],
        repeats=1,
        train_fraction=1.0,
        test_fraction=1.0,
        classifier="logreg",
        C=1.0,
        knn_k=1,
        hog=HOG,
        cnn=CNN,
    )
    with pytest.raises(ValueError, match="CHOP features"):
        compare("bars", Inputs(imgs, labels, split), params, seed=0)


def test_regularisation_is_chosen_on_the_training_split_only(monkeypatch):
    from sklearn.model_selection import GridSearchCV
    from sklearn.pipeline import Pipeline

    from pipeline.experiments.classification import make_classifier

    assert isinstance(make_classifier("linear_svm", [0.01, 1.0], seed=0), GridSearchCV)
    assert not isinstance(make_classifier("linear_svm", 1.0, seed=0), GridSearchCV)
    # spy on every fit and every evaluation of the pipelines the grid search clones; the last feature is the row
    imgs, labels = bars(15)
    split = np.where(np.arange(30) % 3 == 0, "test", "train")
    feats = np.column_stack([imgs.mean(axis=1), imgs.mean(axis=2), np.arange(30)])
    seen = []

    def spy(name, method):
        def wrapped(self, X, *args, **kw):
            seen.append((name, frozenset(np.asarray(X)[:, -1].astype(int).tolist())))
            return method(self, X, *args, **kw)

        return wrapped

    for name in ("fit", "predict", "score"):
        monkeypatch.setattr(Pipeline, name, spy(name, getattr(Pipeline, name)))
    params = dict(
        methods=["chop"],
        repeats=1,
        train_fraction=1.0,
        test_fraction=1.0,
        classifier="linear_svm",
        C=[0.01, 1.0],
        knn_k=1,
        hog=HOG,
        cnn=CNN,
    )
    compare("bars", Inputs(imgs, labels, split, feats), params, seed=0)
    train, test = frozenset(np.flatnonzero(split == "train").tolist()), frozenset(np.flatnonzero(split == "test"))
    fits = [rows for name, rows in seen if name == "fit"]
    assert len(fits) == 2 * 3 + 1  # 3 folds per C, then the refit of the chosen C
    assert all(rows < train for rows in fits[:-1]) and fits[-1] == train  # folds are strict subsets of train
    evaluated = [rows for name, rows in seen if name != "fit"]
    assert all(rows < train for rows in evaluated[:-1])  # every validation fold is training rows
    assert seen[-1] == ("predict", test) and all(not (rows & test) for _, rows in seen[:-1])  # test rows: once


def test_chop_pyramid_settings_hog_cells_and_knn_k_are_chosen_inside_the_training_split(monkeypatch):
    """The pyramid descriptor path: CV picks a frame set and C, HOG a cell size, the kNN a k, each recorded in
    `setting`; the cross-validation sees the training rows only."""
    import json

    import pandas as pd

    from pipeline.experiments import classification as cl
    from pipeline.experiments import descriptor

    imgs, labels = bars(15)
    split = np.where(np.arange(30) % 3 == 0, "test", "train")
    # layer-1 stand-in realisations: the bar's ink pixels, labelled by the bar's orientation bin (0 or 3)
    rows = []
    for i, img in enumerate(imgs):
        yy, xx = np.nonzero(img[::2, ::2])
        rows.append(pd.DataFrame({"layer": 1, "image": i, "x_img": 2.0 * xx, "y_img": 2.0 * yy, "part": 3 * labels[i]}))
    real = pd.concat(rows, ignore_index=True)
    blocks = descriptor.pyramid_blocks(real, np.arange(30), {1: 6}, (28, 28), ["raw", "scale"], (1, 2))
    seen = []
    real_cv = cl.cv_select

    def spy(candidates, y, *a, **kw):
        seen.append(len(y))
        return real_cv(candidates, y, *a, **kw)

    monkeypatch.setattr(cl, "cv_select", spy)
    params = dict(
        methods=["chop", "hog_svm", "pixels_knn"],
        repeats=1,
        train_fraction=1.0,
        test_fraction=1.0,
        classifier="linear_svm",
        C=[0.1, 1.0],
        knn_k=[1, 3],
        hog=HOG,
        hog_cell_sizes=[4, 7],
        hog_solver="liblinear",
        cnn=CNN,
        pyramid={"frame_sets": [["raw"], ["scale"]], "grids": [[1, 2]], "upper_weights": [0.5]},
    )
    res = compare("bars", Inputs(imgs, labels, split, chop_blocks=blocks), params, seed=0)
    assert seen == [20, 20]  # chop and HOG: the 20 training rows only
    assert (res.accuracy >= 0.9).all(), res
    chop = json.loads(res.setting[res.method == "chop"].iloc[0])
    assert chop["frames"] in (["raw"], ["scale"]) and chop["C"] in (0.1, 1.0)
    assert json.loads(res.setting[res.method == "hog_svm"].iloc[0])["cell_size"] in (4, 7)
    assert json.loads(res.setting[res.method == "pixels_knn"].iloc[0])["k"] in (1, 3)


def test_cv_max_train_cross_validates_on_a_stratified_subsample_and_fits_on_all(monkeypatch):
    """`cv_max_train`: the choices see a seeded, stratified subsample of the training rows; the final model, and
    so the accuracy, is fitted on all of them (a subsample as large as the split changes nothing)."""
    from pipeline.experiments import classification as cl

    y = np.repeat([0, 1, 2], [60, 30, 10])
    tr = np.arange(100)
    sub = cl.cv_rows(tr, y, 50, seed=3)
    assert len(sub) == 50 and np.all(np.diff(sub) > 0) and set(sub) <= set(tr)
    assert np.bincount(y[sub]).tolist() == [30, 15, 5]  # every class keeps its share
    assert np.array_equal(sub, cl.cv_rows(tr, y, 50, seed=3)) and not np.array_equal(sub, cl.cv_rows(tr, y, 50, 4))
    assert np.array_equal(cl.cv_rows(tr, y, None, 3), tr) and np.array_equal(cl.cv_rows(tr, y, 100, 3), tr)

    imgs, labels = bars(20)
    split = np.where(np.arange(40) % 4 == 0, "test", "train")
    seen, fitted = [], []
    real_cv, real_svm = cl.cv_select, cl.linear_svm

    def spy(candidates, yy, *a, **kw):
        seen.append(len(yy))
        return real_cv(candidates, yy, *a, **kw)

    class Spy:
        def __init__(self, *a):
            self.m = real_svm(*a)

        def fit(self, x, yy):
            fitted.append(len(yy))
            self.m.fit(x, yy)
            return self

        def predict(self, x):
            return self.m.predict(x)

    monkeypatch.setattr(cl, "cv_select", spy)
    params = dict(methods=["hog_svm"], repeats=1, train_fraction=1.0, test_fraction=1.0, classifier="linear_svm",
                  C=[0.1, 1.0], knn_k=[1], hog=HOG, hog_cell_sizes=[4, 7], cnn=CNN, cv_max_train=12,
                  hog_solver="liblinear")  # fmt: skip
    res = compare("bars", Inputs(imgs, labels, split), params, seed=0)
    assert seen == [12]  # cross-validation on 12 of the 30 training rows
    monkeypatch.setattr(cl, "linear_svm", lambda *a: Spy(*a))
    compare("bars", Inputs(imgs, labels, split), params, seed=0)
    assert fitted[-1] == 30  # the final model: every training row
    full = compare("bars", Inputs(imgs, labels, split), {**params, "cv_max_train": 30}, seed=0)
    none = compare("bars", Inputs(imgs, labels, split), {**params, "cv_max_train": None}, seed=0)
    assert full.accuracy.tolist() == none.accuracy.tolist() and (res.accuracy >= 0.9).all()


def test_cnn_early_stopping_keeps_a_working_network():
    from pipeline.experiments.cnn import cnn_predict, cnn_train

    imgs, labels = bars(20)
    net, classes = cnn_train(imgs, labels, {**CNN, "epochs": 30, "val_fraction": 0.2, "patience": 2}, seed=1)
    assert np.mean(cnn_predict(net, classes, imgs) == labels) >= 0.9


def test_report_verdict_above_the_thesis_is_not_a_failure(tmp_path):
    """Section 3.5's check: an accuracy more than the tolerance above the thesis's is 'reproduced (above the
    thesis)', more than the tolerance below is 'not reproduced', within it 'reproduced'."""
    from pipeline.core.formats import write_parquet
    from pipeline.reporting import report as REPORT

    ours = {"convex": 0.965, "mnist_rbi": 0.488, "mnist_rot": 0.88}  # thesis: 84.15, 77.15, 90.16
    for ds, acc in ours.items():
        (tmp_path / "chop" / ds).mkdir(parents=True)
        summary = pd.DataFrame({"dataset": ds, "method": ["chop", "hog_svm"], "accuracy_mean": [acc, 0.5],
                                "accuracy_std": 0.01, "repeats": 5, "n_train": 959, "n_test": 1600})  # fmt: skip
        write_parquet(summary, tmp_path / "chop" / ds / "classification_summary.parquet")
    got = {f.claim.split(" on ")[1].split(" ")[0]: f.verdict for f in REPORT.check_classification(tmp_path)}
    assert got == {
        "convex": REPORT.ABOVE,
        "mnist_rbi": "not reproduced",
        "mnist_rot": "reproduced",
        "animals": "absent",
    }
    # a rate check without above_ok (e.g. grasp success) keeps both directions
    assert REPORT._rate_finding("5.2", "x", 45.8, 0.60).verdict == "not reproduced"
    assert REPORT._rate_finding("5.2", "x", 45.8, 0.30).verdict == "not reproduced"
    assert REPORT._rate_finding("3.5", "x", 84.15, 0.965, above_ok=True).verdict == REPORT.ABOVE
    assert "class=reproduced" in REPORT._findings_html([REPORT._rate_finding("3.5", "x", 84.15, 0.965, above_ok=True)])


# ----------------------------------------------------------------------------------------------
# The HOG baseline's solver (chop_eval.classify.hog_solver)
# ----------------------------------------------------------------------------------------------
def test_hog_solver_is_a_config_key_whose_error_names_it():
    import copy

    import yaml

    from pipeline.config import validate_config
    from pipeline.core.config import ConfigError
    from pipeline.experiments import classification as cl
    from tests.conftest import ROOT

    config = yaml.safe_load((ROOT / "config.yaml").read_text())
    assert validate_config(copy.deepcopy(config))["chop_eval"]["classify"]["hog_solver"] == "liblinear"
    thesis = yaml.safe_load((ROOT / "profiles" / "mnist_rot_thesis.yaml").read_text())
    assert thesis["chop_eval"]["classify"]["hog_solver"] == "sgd"
    config["chop_eval"]["classify"]["hog_solver"] = "newton"
    with pytest.raises(ConfigError, match=r"chop_eval\.classify\.hog_solver"):
        validate_config(config)
    with pytest.raises(ValueError, match=r"chop_eval\.classify\.hog_solver"):
        cl.linear_svm(1.0, 0, True, "newton")


def test_sgd_solver_has_linearsvc_trade_off_and_classifies():
    """alpha = 1 / (C n_train): the same balance of |w|^2 against the summed losses as LinearSVC's C."""
    from pipeline.experiments import classification as cl

    svm = cl.linear_svm(0.5, 3, True, "sgd", 200)
    assert svm.named_steps["clf"].alpha == pytest.approx(1 / 100) and svm.named_steps["clf"].loss == "hinge"
    assert type(cl.linear_svm(0.5, 3, True, "liblinear", 200).named_steps["clf"]).__name__ == "LinearSVC"
    imgs, labels = bars(20)
    split = np.where(np.arange(40) % 4 == 0, "test", "train")
    params = dict(methods=["hog_svm"], repeats=1, train_fraction=1.0, test_fraction=1.0, classifier="linear_svm",
                  C=[0.1, 1.0], knn_k=[1], hog=HOG, hog_cell_sizes=[7], cnn=CNN, hog_solver="sgd")  # fmt: skip
    res = cl.compare("bars", cl.Inputs(imgs, labels, split), params, seed=0)
    assert '"solver": "sgd"' in res.setting.iloc[0] and (res.accuracy >= 0.9).all()
