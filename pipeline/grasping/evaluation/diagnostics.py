"""Ranking diagnostics for the simulated evaluation (thesis Sections 5.3-5.5): why (or whether) a network trained
on simulated outcomes re-ranks GM's grasps better than GM's own likelihood.

The thesis (5.5) reports only top-grasp success of GM, GEA1 and GEA2. Top-1 depends on a single grasp per scene,
so it is noisy and says little about why one ranking beats another. Here each ranking of the kept test grasps
(the same rows as `simulated.rankings`: the test split of the evaluative dataset, 5.3's kept grasps) is scored by

- the mean within-scene AUC (scenes with both outcomes only; bootstrap 95 % interval over scenes): how well the
  ranking separates a scene's successes from its failures, which is what re-ranking (5.3, 5.5) needs;
- top-1 and top-k success (share of scenes with a success among the k top-ranked), Wilson intervals;
- the oracle ceiling: the share of scenes in which at least one kept grasp succeeds (no ranking beats it).

Rankings: GM's log-likelihood (5.2, the generative model's own order), EM1 / EM2 predicted success probability
(GEA1 / GEA2, 5.3-5.5), a logistic regression on the grasp type alone (fitted on the training split; a ranking
that knows nothing of the object or the pose, so it tells how much of a network's skill is the grasp type's base
rate, 5.3's ten grasp types), and a seeded random order. Ties are broken as in `simulated.ranked` (GM's order,
then candidate id), so top-1 of GM / GEA1 / GEA2 equals `simulated.top_grasp`'s.

The same diagnostics run on the validation scenes (the `val` part of the training split, with the predictions the
`train` stage writes there), and, per network, over the training seeds (evaluative.seeds): `seed_metrics` scores
each seed's network (AUC, top-1, top-5, accuracy at the threshold) and `seed_spread` gives the mean, sample sd,
min and max over seeds. One network trained once is one draw: the seed-to-seed swing is of the size of the
effect 5.5 reports, so a claim needs the spread beside it.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pandas as pd

from pipeline.core.stats import mean_scene_auc, scene_auc, wilson  # scene_auc: re-exported for the diagnostics' users
from pipeline.grasping.evaluation import simulated as SE

#: how the rankings are named in the tables (5.5's GM, GEA1, GEA2, then the two references)
METHODS = {"gm": "GM log-likelihood", "gea1": "EM1 (GEA1)", "gea2": "EM2 (GEA2)", "geal": "EM-L (GEA-L)",
           "grasp_type": "grasp type (logistic)", "random": "random (seeded)"}  # fmt: skip


def predicted(test: pd.DataFrame, pred: pd.DataFrame, model: str = "") -> np.ndarray:
    """A model's p_success for each test row, joined on (scene, candidate); every row must have one."""
    m = test[SE.KEY].merge(pred[[*SE.KEY, "p_success"]], on=SE.KEY, how="left", validate="one_to_one")
    if m["p_success"].isna().any():
        raise ValueError(f"{model}: {int(m['p_success'].isna().sum())} test grasps have no prediction")
    return m["p_success"].to_numpy(float)


def grasp_type_scores(train: pd.DataFrame, test: pd.DataFrame) -> np.ndarray:
    """P(success | grasp type) for each test row: logistic regression on the grasp type one-hot, fitted on the
    training split's rows (class_weight balanced, as Eq. 5.9's weighted loss balances the classes)."""
    from sklearn.linear_model import LogisticRegression

    types = sorted(set(train["grasp_type"]) | set(test["grasp_type"]))
    onehot = lambda d: (d["grasp_type"].to_numpy()[:, None] == np.array(types)[None, :]).astype(float)  # noqa: E731
    model = LogisticRegression(class_weight="balanced", max_iter=1000)  # lbfgs: deterministic, no seed
    model.fit(onehot(train), train["label"].to_numpy().astype(int))
    return model.predict_proba(onehot(test))[:, 1]


def scores(
    test: pd.DataFrame,
    predictions: Mapping[str, pd.DataFrame],
    train: pd.DataFrame | None = None,
    seed: int = 0,
) -> dict[str, np.ndarray]:
    """method -> a score per test row (higher = ranked first): GM's log-likelihood, each model's p_success (named
    by its architecture, simulated.ARCHITECTURE), the grasp-type regression when `train` is given, random."""
    out = {"gm": test["log_likelihood"].to_numpy(float)}
    for model, pred in predictions.items():
        out[SE.ARCHITECTURE.get(model, model)] = predicted(test, pred, model)
    if train is not None:
        out["grasp_type"] = grasp_type_scores(train, test)
    out["random"] = np.random.default_rng(seed).random(len(test))
    return out


def mean_interval(values: np.ndarray, n_boot: int = 2000, seed: int = 0) -> tuple[float, float, float]:
    """Mean and percentile-bootstrap 95 % interval over the values (scenes are the sampling unit)."""
    v = np.asarray(values, float)
    v = v[~np.isnan(v)]
    if len(v) == 0:
        return np.nan, np.nan, np.nan
    idx = np.random.default_rng(seed).integers(0, len(v), size=(n_boot, len(v)))
    boots = v[idx].mean(axis=1)
    return float(v.mean()), float(np.quantile(boots, 0.025)), float(np.quantile(boots, 0.975))


def top_k(ranked: pd.DataFrame, k: int) -> pd.Series:
    """Per scene (sorted): whether a success is among the k first-ranked grasps (`position` < k)."""
    hit = ranked["label"].astype(bool) & (ranked["position"] < k)
    return hit.groupby(ranked["scene_id"]).any().sort_index()


def ranked_by(test: pd.DataFrame, score: np.ndarray) -> pd.DataFrame:
    """The test rows with their `position` in the scene, highest score first, ties as in simulated.ranked."""
    return SE.ranked(test, -np.asarray(score, float))


def diagnostics(
    test: pd.DataFrame, methods: Mapping[str, np.ndarray], n_boot: int = 2000, seed: int = 0, ks: tuple = (1, 5)
) -> pd.DataFrame:
    """One row per ranking: mean within-scene AUC with its bootstrap interval and scene count, top-k success
    (k in `ks`) with Wilson intervals, and the oracle ceiling (identical for every ranking)."""
    oracle = test["label"].astype(bool).groupby(test["scene_id"]).any()
    o_lo, o_hi = wilson(int(oracle.sum()), len(oracle))
    rows = []
    for method, s in methods.items():
        a = scene_auc(test["scene_id"].to_numpy(), test["label"].to_numpy(), s)
        mean, lo, hi = mean_interval(a["auc"].to_numpy(), n_boot, seed)
        row = {"method": method, "auc": mean, "auc_lo": lo, "auc_hi": hi, "auc_scenes": int(a["auc"].notna().sum())}
        r = ranked_by(test, s)
        for k in ks:
            hit = top_k(r, k)
            klo, khi = wilson(int(hit.sum()), len(hit))
            row |= {f"top{k}": hit.mean(), f"top{k}_lo": klo, f"top{k}_hi": khi, f"top{k}_successes": int(hit.sum())}
        row |= {"scenes": len(oracle), "oracle": oracle.mean(), "oracle_lo": o_lo, "oracle_hi": o_hi,
                "oracle_successes": int(oracle.sum())}  # fmt: skip
        rows.append(row)
    return pd.DataFrame(rows)


def top_k_curve(test: pd.DataFrame, methods: Mapping[str, np.ndarray], max_k: int = 10) -> pd.DataFrame:
    """Per ranking and k = 1..max_k: the share of scenes with a success among the k first-ranked grasps."""
    rows = []
    for method, s in methods.items():
        r = ranked_by(test, s)
        for k in range(1, max_k + 1):
            hit = top_k(r, k)
            rows.append({"method": method, "k": k, "rate": hit.mean(), "successes": int(hit.sum()), "scenes": len(hit)})
    return pd.DataFrame(rows, columns=["method", "k", "rate", "successes", "scenes"])


def auc_breakdown(test: pd.DataFrame, methods: Mapping[str, np.ndarray], n_boot: int = 2000, seed: int = 0):
    """Where the rankings fail: mean within-scene AUC per object class (over that class's scenes) and per grasp
    type (AUC among a scene's grasps of that type only: does the ranking order grasps of one type?). Rows:
    method, by ('class_name' / 'grasp_type'), group, auc, auc_lo, auc_hi, auc_scenes."""
    cls = test.groupby("scene_id")["class_name"].first()
    rows = []
    for method, s in methods.items():
        a = scene_auc(test["scene_id"].to_numpy(), test["label"].to_numpy(), s).set_index("scene_id")
        a["class_name"] = cls.reindex(a.index).to_numpy()
        for group, sub in a.groupby("class_name"):
            m, lo, hi = mean_interval(sub["auc"].to_numpy(), n_boot, seed)
            rows.append({"method": method, "by": "class_name", "group": group, "auc": m, "auc_lo": lo,
                         "auc_hi": hi, "auc_scenes": int(sub["auc"].notna().sum())})  # fmt: skip
        s = np.asarray(s, float)
        for group, idx in test.groupby("grasp_type").indices.items():
            sub = test.iloc[idx]
            t = scene_auc(sub["scene_id"].to_numpy(), sub["label"].to_numpy(), s[idx])
            m, lo, hi = mean_interval(t["auc"].to_numpy(), n_boot, seed)
            rows.append({"method": method, "by": "grasp_type", "group": group, "auc": m, "auc_lo": lo,
                         "auc_hi": hi, "auc_scenes": int(t["auc"].notna().sum())})  # fmt: skip
    return pd.DataFrame(rows, columns=["method", "by", "group", "auc", "auc_lo", "auc_hi", "auc_scenes"])


#: what `seed_metrics` measures per (seed, network)
SEED_METRICS = ("auc", "top1", "top5", "accuracy")


def seed_metrics(
    test: pd.DataFrame,
    predictions_by_seed: Mapping[int, Mapping[str, pd.DataFrame]],
    threshold: float = 0.5,
    thresholds: Mapping[str, Mapping[int, Mapping[str, float]]] | None = None,
) -> pd.DataFrame:
    """One row per (training seed, network): mean within-scene AUC, top-1 and top-5 success (as `diagnostics`)
    and the accuracy of p_success >= threshold (as Tables 5.3-5.4). Columns: seed, method, *SEED_METRICS; with
    `thresholds` (name -> seed -> model -> threshold, simulated.confusions' `prior` / `val`) also the majority-class
    rate of the rows and `accuracy_<name>` per entry."""
    label = test["label"].to_numpy().astype(bool)
    extra = list(thresholds or {})
    rows = []
    for seed, preds in predictions_by_seed.items():
        for model, pred in preds.items():
            s = predicted(test, pred, model)
            r = ranked_by(test, s)
            acc = lambda t, s=s: float(((s >= t) == label).mean()) if len(s) else np.nan  # noqa: E731
            row = {"seed": int(seed), "method": SE.ARCHITECTURE.get(model, model),
                   "auc": mean_scene_auc(test["scene_id"].to_numpy(), label, s),
                   "top1": float(top_k(r, 1).mean()), "top5": float(top_k(r, 5).mean()), "accuracy": acc(threshold)}  # fmt: skip
            if extra:
                row["majority"] = SE.majority_rate(label)
                row |= {f"accuracy_{n}": acc(float(thresholds[n][seed][model])) for n in extra}
            rows.append(row)
    more = ["majority", *(f"accuracy_{n}" for n in extra)] if extra else []
    return pd.DataFrame(rows, columns=["seed", "method", *SEED_METRICS, *more])


def accuracy_metrics(per_seed: pd.DataFrame) -> tuple[str, ...]:
    """SEED_METRICS and the extra accuracy columns `seed_metrics` wrote (majority, accuracy_<name>)."""
    extra = [c for c in per_seed.columns if c == "majority" or c.startswith("accuracy_")]
    return (*SEED_METRICS, *extra)


def seed_spread(per_seed: pd.DataFrame, by: tuple = ("method",), metrics: tuple | None = None) -> pd.DataFrame:
    """Per group of `by`: the number of seeds and, per metric, the mean, sample sd (ddof 1; NaN for one seed),
    min and max over the seeds (columns <metric>_mean, _sd, _min, _max). A seed without a value (an AUC where no
    scene has both outcomes) makes the group's statistics NaN: a mean over fewer seeds than `seeds` says is none."""
    metrics = accuracy_metrics(per_seed) if metrics is None else metrics
    g = per_seed.groupby(list(by), sort=False)
    out = g.size().rename("seeds").to_frame()
    for m in metrics:
        v = g[m]
        complete = v.count() == out["seeds"]
        for stat, value in {"mean": v.mean(), "sd": v.std(ddof=1), "min": v.min(), "max": v.max()}.items():
            out[f"{m}_{stat}"] = value.where(complete)
    return out.reset_index()


# ----------------------------------------------------------------------------------------------
# Views: Markdown and figure
# ----------------------------------------------------------------------------------------------
def _ci(v: float, lo: float, hi: float, pct: bool = True) -> str:
    if pd.isna(v):
        return "-"
    f = (lambda x: f"{100 * x:.1f}") if pct else (lambda x: f"{x:.3f}")
    return f"{f(v)} ({f(lo)}-{f(hi)})"


def diagnostics_markdown(d: pd.DataFrame) -> pd.DataFrame:
    """The headline table: AUC, top-1, top-5, oracle per ranking (and split, when the table has one)."""
    return pd.DataFrame([{
        **({"split": r["split"]} if "split" in d else {}),
        "ranking": METHODS.get(r["method"], r["method"]),
        "mean within-scene AUC (95 % CI)": _ci(r["auc"], r["auc_lo"], r["auc_hi"], pct=False),
        "AUC scenes": int(r["auc_scenes"]),
        "top-1 % (95 % CI)": _ci(r["top1"], r["top1_lo"], r["top1_hi"]),
        "top-1 n": f"{int(r['top1_successes'])}/{int(r['scenes'])}",
        "top-5 % (95 % CI)": _ci(r["top5"], r["top5_lo"], r["top5_hi"]),
        "oracle % (95 % CI)": _ci(r["oracle"], r["oracle_lo"], r["oracle_hi"]),
    } for _, r in d.iterrows()])  # fmt: skip


def seed_markdown(spread: pd.DataFrame) -> pd.DataFrame:
    """The spread over seeds: per network (and split) 'mean (min-max), sd' of AUC, top-1, top-5, accuracy."""

    def cell(r, m):
        f = (lambda x: f"{x:.3f}") if m == "auc" else (lambda x: f"{100 * x:.1f}")
        if pd.isna(r[f"{m}_mean"]):
            return "-"
        sd = "-" if pd.isna(r[f"{m}_sd"]) else f(r[f"{m}_sd"])
        return f"{f(r[f'{m}_mean'])} ({f(r[f'{m}_min'])}-{f(r[f'{m}_max'])}), sd {sd}"

    names = {"auc": "mean within-scene AUC", "top1": "top-1 %", "top5": "top-5 %", "accuracy": "accuracy %",
             "majority": "majority-class %", "accuracy_prior": "prior-shifted accuracy %",
             "accuracy_val": "accuracy % at the val threshold"}  # fmt: skip
    metrics = [m for m in names if f"{m}_mean" in spread]
    return pd.DataFrame([{
        **({"split": r["split"]} if "split" in spread else {}),
        "network": METHODS.get(r["method"], r["method"]), "seeds": int(r["seeds"]),
        **{f"{names[m]}: mean (min-max), sd": cell(r, m) for m in metrics},
    } for _, r in spread.iterrows()])  # fmt: skip


def breakdown_markdown(b: pd.DataFrame) -> pd.DataFrame:
    """AUC per class / grasp type: one row per (split,) group, one column per ranking ('mean (scenes)')."""
    cell = b.assign(v=[("-" if pd.isna(a) else f"{a:.2f}") + f" ({n})" for a, n in zip(b["auc"], b["auc_scenes"])])
    wide = cell.pivot_table(
        index=[*(["split"] if "split" in b else []), "by", "group"],
        columns="method",
        values="v",
        aggfunc="first",
        sort=False,
    )
    wide = wide[[m for m in dict.fromkeys(b["method"])]]
    wide.columns = [METHODS.get(m, m) for m in wide.columns]
    return wide.reset_index()


def diagnostics_figure(d: pd.DataFrame, curve: pd.DataFrame, per_seed: pd.DataFrame | None = None):
    """Per split (one row of panels; the table's `split` column, or one row): left, mean within-scene AUC per
    ranking with bootstrap intervals (0.5 = chance), each training seed's AUC of a network as a dot (`per_seed`,
    `seed_metrics`' rows with a split); right, top-k success against k per ranking, the oracle ceiling dashed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    splits = list(dict.fromkeys(d["split"])) if "split" in d else [None]
    fig, axes = plt.subplots(len(splits), 2, figsize=(10, 4 * len(splits)), squeeze=False)
    for (a, b), split in zip(axes, splits):
        ds = d if split is None else d[d["split"] == split]
        cs = curve if split is None else curve[curve["split"] == split]
        name = "test" if split is None else split
        x = np.arange(len(ds))
        err = np.abs(np.vstack([ds["auc"] - ds["auc_lo"], ds["auc_hi"] - ds["auc"]]).astype(float))
        a.bar(x, np.nan_to_num(ds["auc"].to_numpy(float)), yerr=np.nan_to_num(err), capsize=3)
        if per_seed is not None and len(ds):
            ps = per_seed if split is None else per_seed[per_seed["split"] == split]
            pos = {m: i for i, m in enumerate(ds["method"])}
            ps = ps[ps["method"].isin(pos)]
            a.scatter(ps["method"].map(pos) + 0.25, ps["auc"], s=12, color="k", zorder=3, label="one training seed")
            if len(ps):
                a.legend(fontsize=7, loc="lower left")
        a.axhline(0.5, color="grey", ls=":", lw=1)
        a.set_xticks(x, [METHODS.get(m, m) for m in ds["method"]], rotation=30, ha="right", fontsize=8)
        a.set_ylim(0, 1)
        a.set_ylabel(f"{name}: mean within-scene AUC (95 % CI)")
        for method, c in cs.groupby("method", sort=False):
            b.plot(c["k"], c["rate"], marker="o", ms=3, label=METHODS.get(method, method))
        if len(ds):
            b.axhline(float(ds["oracle"].iloc[0]), color="k", ls="--", lw=1, label="oracle")
        b.set_xlabel("k (top-ranked grasps per scene)")
        b.set_ylabel(f"{name}: scenes with a success in the top k")
        b.set_ylim(0, 1)
        b.legend(fontsize=7)
    fig.suptitle("Ranking diagnostics on the validation and test scenes (5.5)")
    fig.tight_layout()
    return fig
