"""Shape classification from CHOP representations and three baselines (thesis Section 3.5, Chapter 6).

Protocol (Tables 3.4-3.5): repeated seeded splits, mean and standard deviation of the accuracy. Here each
repeat fits on a stratified fraction of the dataset's train split and scores a stratified fraction of its
test split, so the CHOP vocabulary (learned, without labels, on the train split) never saw a test image.
Every method sees exactly the same split in the same repeat:

- `chop`: the Section 3.5 pyramid bag of parts (`pipeline.experiments.descriptor`), its frames, grid and
  upper-layer weight chosen with C by cross-validation inside each training split, into a linear SVM (Section 3.5
  used a loss inside inference [158]; that extension is out of the thesis's scope and not reproduced). A fixed
  feature matrix (`Inputs.chop_features`, standardised) is still accepted.
- `pixels_knn`: raw-pixel k-nearest neighbours (Euclidean), the flat baseline; k by cross-validation.
- `hog_svm`: OpenCV HOG (every constructor argument passed, see `hog_descriptor`) and a linear SVM; cell size
  and C by cross-validation.
- `cnn`: a small PyTorch CNN trained on CPU from scratch (`pipeline.experiments.cnn`), the "deep network" side of
  Chapter 6's comparison; early stopping on a validation split carved from the training images.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa

from pipeline.experiments.cnn import cnn_fit_predict
from pipeline.experiments.splits import seeded_splits

METHODS = ("chop", "pixels_knn", "hog_svm", "cnn")

RESULTS_SCHEMA = pa.schema(
    [
        ("dataset", pa.string()),
        ("method", pa.string()),
        ("repeat", pa.int32()),
        ("accuracy", pa.float64()),
        ("n_train", pa.int32()),
        ("n_test", pa.int32()),
        ("n_features", pa.int32()),
        ("fit_s", pa.float64()),
        ("predict_s", pa.float64()),
        ("setting", pa.string()),
    ]
)

SUMMARY_SCHEMA = pa.schema(
    [
        ("dataset", pa.string()),
        ("method", pa.string()),
        ("accuracy_mean", pa.float64()),
        ("accuracy_std", pa.float64()),
        ("repeats", pa.int32()),
        ("n_train", pa.int32()),
        ("n_test", pa.int32()),
    ]
)


# ----------------------------------------------------------------------------------------------
# Feature maps and classifiers
# ----------------------------------------------------------------------------------------------
def hog_descriptor(params: Mapping[str, Any]):
    """A cv2.HOGDescriptor with every constructor argument given explicitly.

    The short constructor's defaults (gammaCorrection in particular) differ between OpenCV 4.14 and 5.x, and the
    features with them, so nothing is left to them.
    """
    import cv2

    w, b, s, c = (int(params[k]) for k in ("win_size", "block_size", "block_stride", "cell_size"))
    return cv2.HOGDescriptor(
        _winSize=(w, w),
        _blockSize=(b, b),
        _blockStride=(s, s),
        _cellSize=(c, c),
        _nbins=int(params["nbins"]),
        _derivAperture=int(params["deriv_aperture"]),
        _winSigma=float(params["win_sigma"]),
        _histogramNormType=int(params["histogram_norm_type"]),
        _L2HysThreshold=float(params["l2_hys_threshold"]),
        _gammaCorrection=bool(params["gamma_correction"]),
        _nlevels=int(params["nlevels"]),
        _signedGradient=bool(params["signed_gradient"]),
    )


def hog_features(images: np.ndarray, params: Mapping[str, Any]) -> np.ndarray:
    """HOG of each uint8 image (N x H x W), resized to the window when their sizes differ."""
    import cv2

    hog = hog_descriptor(params)
    w = int(params["win_size"])
    feats = []
    for img in np.asarray(images, dtype=np.uint8):
        if img.shape != (w, w):
            img = cv2.resize(img, (w, w), interpolation=cv2.INTER_AREA)
        feats.append(hog.compute(np.ascontiguousarray(img)).ravel())
    return np.asarray(feats, dtype=np.float32)


def pixel_features(images: np.ndarray) -> np.ndarray:
    return np.asarray(images, dtype=np.float32).reshape(len(images), -1) / 255.0


def make_classifier(kind: str, C: float | Sequence[float], seed: int):
    """A standardised scikit-learn classifier (`linear_svm`, `logreg`, `rbf_svm`) for a fixed CHOP feature matrix.

    With several values of `C` the regularisation is chosen by 3-fold cross-validation on the training split
    alone (never on the test split), the same way for CHOP and for the HOG baseline.
    """
    from sklearn.linear_model import LogisticRegression
    from sklearn.model_selection import GridSearchCV, StratifiedKFold
    from sklearn.pipeline import Pipeline
    from sklearn.preprocessing import StandardScaler
    from sklearn.svm import SVC, LinearSVC

    grid = [float(c) for c in np.atleast_1d(C)]
    if kind == "linear_svm":
        clf = LinearSVC(C=grid[0], dual="auto", max_iter=20000, random_state=seed)
    elif kind == "logreg":
        clf = LogisticRegression(C=grid[0], max_iter=5000, random_state=seed)
    elif kind == "rbf_svm":
        clf = SVC(C=grid[0], kernel="rbf", gamma="scale", random_state=seed)
    else:
        raise ValueError(f"unknown classifier {kind!r}")
    model = Pipeline([("scale", StandardScaler()), ("clf", clf)])
    if len(grid) == 1:
        return model
    folds = StratifiedKFold(n_splits=3, shuffle=True, random_state=seed)
    return GridSearchCV(model, {"clf__C": grid}, cv=folds, n_jobs=1)


def knn_predict(x_train: np.ndarray, y_train: np.ndarray, x_test: np.ndarray, k: int) -> np.ndarray:
    """k-nearest-neighbour vote in Euclidean distance (scikit-learn, brute force)."""
    from sklearn.neighbors import KNeighborsClassifier

    model = KNeighborsClassifier(n_neighbors=min(k, len(x_train)), algorithm="brute")
    return model.fit(x_train, y_train).predict(x_test)


# ----------------------------------------------------------------------------------------------
# Cross-validation inside the training split
# ----------------------------------------------------------------------------------------------
HOG_SOLVERS = ("liblinear", "sgd")


def linear_svm(C: float, seed: int, scale: bool, solver: str = "liblinear", n_train: int = 1):
    """The linear SVM of the `chop` (pyramid) and `hog_svm` methods, standardised first when `scale` (HOG; the
    pyramid's blocks are normalised already); `cv_select` scores it on the folds, `compare` fits the chosen one.

    `solver` (`chop_eval.classify.hog_solver`): `liblinear` is LinearSVC (squared hinge, solved to convergence: a
    fit on standardised HOG of thousands of images takes minutes); `sgd` is SGDClassifier with the hinge loss and
    averaged iterates, whose cost grows linearly with the rows, its regularisation alpha = 1 / (C n_train) the same
    trade-off as LinearSVC's C over `n_train` rows (0.5 |w|^2 + C sum of losses, divided by C n_train).
    """
    from sklearn.pipeline import Pipeline
    from sklearn.preprocessing import StandardScaler

    if solver == "sgd":
        from sklearn.linear_model import SGDClassifier

        alpha = 1.0 / (float(C) * max(int(n_train), 1))
        clf = SGDClassifier(loss="hinge", alpha=alpha, average=True, max_iter=50, tol=1e-4, random_state=seed)
    elif solver == "liblinear":
        from sklearn.svm import LinearSVC

        clf = LinearSVC(C=float(C), dual="auto", max_iter=20000, random_state=seed)
    else:
        raise ValueError(f"unknown chop_eval.classify.hog_solver {solver!r} (one of {', '.join(HOG_SOLVERS)})")
    return Pipeline([("scale", StandardScaler()), ("clf", clf)]) if scale else clf


def cv_select(
    candidates: Sequence[Any],
    y: np.ndarray,
    C: float | Sequence[float],
    seed: int,
    scale: bool = False,
    folds: int = 3,
    solver: str = "liblinear",
) -> tuple[int, float, float]:
    """(candidate index, C, mean fold accuracy) of the best linear SVM over candidate feature matrices x C.

    Candidates are the training rows only (dense or sparse, one per setting); folds are stratified and seeded, so
    the test split never enters the choice. Ties keep the earlier candidate and the smaller C. A single candidate
    and a single C skip the folds (score nan).
    """
    from sklearn.model_selection import StratifiedKFold

    grid = [float(c) for c in np.atleast_1d(C)]
    if len(candidates) == 1 and len(grid) == 1:
        return 0, grid[0], float("nan")
    k = max(2, min(folds, int(np.bincount(np.unique(y, return_inverse=True)[1]).min())))
    splits = list(StratifiedKFold(n_splits=k, shuffle=True, random_state=seed % 2**32).split(np.zeros(len(y)), y))
    best = (-1.0, 0, grid[0])
    for i, x in enumerate(candidates):
        for c in grid:
            acc = np.mean(
                [
                    np.mean(linear_svm(c, seed, scale, solver, len(f)).fit(x[f], y[f]).predict(x[v]) == y[v])
                    for f, v in splits
                ]
            )
            if acc > best[0] + 1e-12:
                best = (float(acc), i, c)
    return best[1], best[2], best[0]


def cv_rows(train: np.ndarray, y: np.ndarray, max_rows: int | None, seed: int) -> np.ndarray:
    """The training rows cross-validation runs on: all of `train`, or a stratified, seeded subsample of at most
    `max_rows` of them (every class keeps its share), in their original order."""
    train = np.asarray(train)
    if not max_rows or len(train) <= max_rows:
        return train
    from sklearn.model_selection import train_test_split

    keep, _ = train_test_split(train, train_size=int(max_rows), stratify=y[train], random_state=seed % 2**32)
    return np.sort(keep)


def cv_knn(x: np.ndarray, y: np.ndarray, ks: Sequence[int], seed: int, folds: int = 3) -> int:
    """The kNN's k chosen by stratified k-fold accuracy on the training rows (ties: the smaller k)."""
    from sklearn.model_selection import StratifiedKFold

    ks = [int(k) for k in np.atleast_1d(ks)]
    if len(ks) == 1:
        return ks[0]
    n = max(2, min(folds, int(np.bincount(np.unique(y, return_inverse=True)[1]).min())))
    splits = list(StratifiedKFold(n_splits=n, shuffle=True, random_state=seed % 2**32).split(np.zeros(len(y)), y))
    scores = [np.mean([np.mean(knn_predict(x[f], y[f], x[v], k) == y[v]) for f, v in splits]) for k in ks]
    return ks[int(np.argmax(scores))]


def hog_params(params: Mapping[str, Any], cell: int) -> dict[str, Any]:
    """HOG settings for one cell size: blocks of 2 x 2 cells, stride one cell (the layout of the default)."""
    return {**params, "cell_size": int(cell), "block_size": 2 * int(cell), "block_stride": int(cell)}


# ----------------------------------------------------------------------------------------------
# One comparison
# ----------------------------------------------------------------------------------------------
@dataclass
class Inputs:
    """What the methods need for one dataset: images, labels, train/test split and the CHOP features.

    `chop_blocks` (`pipeline.experiments.descriptor.PyramidBlocks`, rows aligned with images) is the Section 3.5
    descriptor whose setting is chosen by cross-validation; `chop_features` a fixed matrix (standardised)."""

    images: np.ndarray  # N x H x W uint8
    labels: np.ndarray  # N
    split: np.ndarray  # N of "train"/"test"
    chop_features: np.ndarray | None = None  # N x F (rows aligned with images)
    chop_blocks: Any = None


def compare(
    dataset: str,
    data: Inputs,
    params: Mapping[str, Any],
    seed: int,
    threads: int = 1,
    log: Callable[[str], None] | None = None,
) -> pd.DataFrame:
    """Every method of `params["methods"]` on the same seeded splits; one row per (method, repeat).

    `params` is the `chop_eval.classify` config section. Every tuned setting is chosen inside each repeat's
    training split by 3-fold cross-validation: CHOP's frames, pyramid grid and upper-layer weight with C
    (`params["pyramid"]`), HOG's cell size with C (`hog_cell_sizes`), the kNN's k (`knn_k` as a list), and the
    CNN stops early on a validation split carved from the training images (`cnn.val_fraction`, `cnn.patience`).
    The chosen setting is the `setting` column. `cv_max_train` runs those choices on a stratified subsample of
    each training split (`cv_rows`), as a thesis-size split needs; the final model still fits every training row.
    """
    import json

    from pipeline.experiments import descriptor

    methods = list(params["methods"])
    if "chop" in methods and data.chop_features is None and data.chop_blocks is None:
        raise ValueError("chop requested but no CHOP features given")
    splits = seeded_splits(
        data.split,
        data.labels,
        int(params["repeats"]),
        float(params["train_fraction"]),
        float(params["test_fraction"]),
        seed,
    )
    cache: dict[Any, Any] = {}

    def cached(key, make):
        if key not in cache:
            cache[key] = make()
        return cache[key]

    chop_settings = descriptor.settings(params["pyramid"]) if data.chop_blocks is not None else []
    layers = sorted({k[1] for k in data.chop_blocks.blocks}) if data.chop_blocks is not None else []
    cells = [int(c) for c in np.atleast_1d(params.get("hog_cell_sizes", [params["hog"]["cell_size"]]))]

    rows = []
    y = np.asarray(data.labels)
    for r, (tr, te) in enumerate(splits):
        rseed = (seed + r) % 2**32
        cv = cv_rows(tr, y, params.get("cv_max_train"), rseed)  # the rows every choice is cross-validated on
        for method in methods:
            t0 = time.perf_counter()
            setting = ""
            if method == "cnn":
                pred = cnn_fit_predict(data.images[tr], y[tr], data.images[te], params["cnn"], seed + r, threads)
                t1 = t2 = time.perf_counter()
                n_feat = int(np.prod(data.images.shape[1:]))
            elif method == "pixels_knn":
                x = cached("pixels", lambda: pixel_features(data.images))
                n_feat = x.shape[1]
                k = cv_knn(x[cv], y[cv], params["knn_k"], rseed)
                setting = json.dumps({"k": k})
                t1 = time.perf_counter()
                pred = knn_predict(x[tr], y[tr], x[te], k)
                t2 = time.perf_counter()
            elif method == "hog_svm":
                xs = [
                    cached(("hog", c), lambda c=c: hog_features(data.images, hog_params(params["hog"], c)))
                    for c in cells
                ]
                solver = params["hog_solver"]
                i, C, score = cv_select([x[cv] for x in xs], y[cv], params["C"], rseed, scale=True, solver=solver)
                x = xs[i]
                n_feat = x.shape[1]
                setting = json.dumps({"cell_size": cells[i], "C": C, "cv": round(score, 4), "solver": solver})
                model = linear_svm(C, rseed, True, solver, len(tr)).fit(x[tr], y[tr])
                t1 = time.perf_counter()
                pred = model.predict(x[te])
                t2 = time.perf_counter()
            elif data.chop_blocks is not None:
                xs = [
                    cached(
                        ("chop", i),
                        lambda s=s: data.chop_blocks.assemble(
                            s["frames"], s["grid"], descriptor.layer_weights(layers, s["upper_weight"])
                        ),
                    )
                    for i, s in enumerate(chop_settings)
                ]
                i, C, score = cv_select([x[cv] for x in xs], y[cv], params["C"], rseed, scale=False)
                x = xs[i]
                n_feat = x.shape[1]
                setting = json.dumps({**chop_settings[i], "C": C, "cv": round(score, 4)})
                model = linear_svm(C, rseed, False).fit(x[tr], y[tr])
                t1 = time.perf_counter()
                pred = model.predict(x[te])
                t2 = time.perf_counter()
            else:
                x = np.asarray(data.chop_features, dtype=np.float64)
                n_feat = x.shape[1]
                model = make_classifier(params["classifier"], params["C"], rseed).fit(x[tr], y[tr])
                t1 = time.perf_counter()
                pred = model.predict(x[te])
                t2 = time.perf_counter()
            acc = float(np.mean(pred == y[te]))
            rows.append((dataset, method, r, acc, len(tr), len(te), n_feat, t1 - t0, t2 - t1, setting))
            if log:
                log(f"{dataset} repeat {r} {method}: accuracy {acc:.4f} ({len(tr)} train, {len(te)} test) {setting}")
    return pd.DataFrame(rows, columns=RESULTS_SCHEMA.names)


def summarise(results: pd.DataFrame) -> pd.DataFrame:
    """Mean and standard deviation (ddof=1, as over trials) of the accuracy per (dataset, method)."""
    g = results.groupby(["dataset", "method"], sort=False)
    out = g.agg(
        accuracy_mean=("accuracy", "mean"),
        accuracy_std=("accuracy", lambda a: float(np.std(a, ddof=1)) if len(a) > 1 else 0.0),
        repeats=("repeat", "nunique"),
        n_train=("n_train", "first"),
        n_test=("n_test", "first"),
    ).reset_index()
    return out


def table_view(summary: pd.DataFrame) -> pd.DataFrame:
    """Tables 3.3-3.5 layout: one row per method, one column per dataset, 'mean +- std' in percent."""
    cell = summary.assign(
        cell=[f"{100 * m:.2f} ± {100 * s:.2f}" for m, s in zip(summary.accuracy_mean, summary.accuracy_std)]
    )
    wide = cell.pivot(index="method", columns="dataset", values="cell")
    order = [m for m in METHODS if m in wide.index] + [m for m in wide.index if m not in METHODS]
    columns = list(dict.fromkeys(summary.dataset))  # datasets in the order the config lists them
    return wide.loc[order, columns].reset_index().rename_axis(columns=None)
