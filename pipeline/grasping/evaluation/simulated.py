"""The simulated evaluation of the generative-evaluative architectures (thesis Section 5.5): Tables 5.3-5.4,
prediction accuracy, top-ranked grasp success of GM, GEA1, GEA2 (and the random source), Figure 5.12.

Inputs: the test split of the evaluative dataset (`dataset.DATASET_SCHEMA`: kept grasps only, so table collisions,
contact at waypoint 0, unstable and dropped grasps are ignored as in 5.5), each evaluative model's predictions on it
(scene_id, candidate_id, p_success) and, optionally, the random source's rollouts and candidates on the same scenes.

- Confusion (Tables 5.3-5.4): rows GTS / GTF (ground truth), columns PS / PF (predicted: p_success >= threshold,
  0.5 for the 2-way softmax); recall of a ground-truth class = its correctly predicted share; accuracy over all.
  Beside it (not in the thesis): the majority-class rate of the test grasps, and the accuracy at two thresholds
  fixed before the test split is read. The networks are trained balanced (5.5: equal weight to successes and
  failures), so 0.5 is the Bayes threshold for a 50 % prior, not the data's: `prior`, the logit shifted by the
  training rows' success odds over the loss-weighted odds they were trained at (Saerens et al. 2002; p' >= 0.5 is
  p >= `prior_threshold`), and `val`, the threshold that maximises accuracy on the validation scenes
  (`val_threshold`). The 0.5 row stays the thesis-comparable one.
- Rankings: GM orders a scene's grasps by its likelihood rank (`rank`, lower first; the candidate id where a source
  has no rank), GEA1 / GEA2 by predicted success probability (higher first; ties by the GM order), the random
  source by its candidate id (its draw order). Top-grasp success = the share of scenes whose first grasp in the
  ranking succeeded, over the scenes with at least one kept grasp; 95 % Wilson intervals (evaluation.wilson).
- Figure 5.12: success rate of the grasp at rank r (0 = top) over the scenes with at least r + 1 kept grasps.
- Per class: top-grasp success per object class and method.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import pandas as pd

from pipeline.core.stats import wilson
from pipeline.grasping.evaluation.generative import counted

KEY = ["scene_id", "candidate_id"]
#: how the accuracy thresholds beside 0.5 are named in the tables
ACCURACY_NAMES = {"prior": "prior-shifted accuracy", "val": "accuracy at the validation-chosen threshold"}
TABLE_FORM = {"gea1": "5.3", "gea2": "5.4"}  # the thesis's table of each network's confusion
#: evaluative model -> the generative-evaluative architecture it belongs to (5.5)
ARCHITECTURE = {"em1": "gea1", "em2": "gea2", "eml": "geal"}  # geal: EM-L's, beyond the thesis


def confusion(label: np.ndarray, p: np.ndarray, threshold: float = 0.5) -> dict[str, float]:
    """Counts and recalls in the form of Tables 5.3-5.4, and accuracy."""
    y = np.asarray(label).astype(bool)
    ps = np.asarray(p, float) >= threshold
    c = {
        "gts_ps": int((y & ps).sum()),
        "gts_pf": int((y & ~ps).sum()),
        "gtf_ps": int((~y & ps).sum()),
        "gtf_pf": int((~y & ~ps).sum()),
    }
    gts, gtf = c["gts_ps"] + c["gts_pf"], c["gtf_ps"] + c["gtf_pf"]
    return {
        "grasps": len(y),
        **c,
        "recall_success": c["gts_ps"] / gts if gts else np.nan,
        "recall_failure": c["gtf_pf"] / gtf if gtf else np.nan,
        "accuracy": (c["gts_ps"] + c["gtf_pf"]) / len(y) if len(y) else np.nan,
    }


def prior_threshold(label: np.ndarray, weight: np.ndarray | None = None) -> float:
    """The Bayes threshold on p_success of a network trained on rows `label` with loss weights `weight`, for a
    deployment prior equal to those rows' success rate (Saerens et al. 2002): the network's posterior carries the
    loss-weighted prior (balanced: 0.5); shifting its odds by the data's over the weighted prior's and asking
    p' >= 0.5 is p >= 1 / (1 + shift). Unweighted training: shift 1, threshold 0.5."""
    y = np.asarray(label, float)
    w = np.ones_like(y) if weight is None else np.asarray(weight, float)
    rate, trained = y.mean(), (w * y).sum() / w.sum()
    if not (0 < rate < 1 and 0 < trained < 1):
        return 0.5  # one class only: no prior to shift
    return float(1.0 / (1.0 + (rate / (1 - rate)) / (trained / (1 - trained))))


def val_threshold(label: np.ndarray, p: np.ndarray) -> float:
    """The threshold on p_success that maximises accuracy on (validation) grasps: a cut between consecutive
    distinct scores (their midpoint; above the highest = predict failure everywhere); ties in accuracy: the first
    cut from the top, i.e. the highest threshold."""
    y, p = np.asarray(label).astype(bool), np.asarray(p, float)
    if len(y) == 0:
        return 0.5
    order = np.argsort(-p, kind="stable")
    ps, ys = p[order], y[order]
    # predicted success = the k highest scores; only cuts where the score changes (k = 0 and k = n included)
    k = np.r_[0, np.flatnonzero(np.diff(ps) != 0) + 1, len(ps)]
    tp = np.r_[0, np.cumsum(ys)][k]
    acc = (tp + (~ys).sum() - (k - tp)) / len(ys)
    best = k[int(np.argmax(acc))]
    if best == 0:
        return float(np.nextafter(ps[0], np.inf))
    if best == len(ps):
        return float(ps[-1])
    return float(0.5 * (ps[best - 1] + ps[best]))


def majority_rate(label: np.ndarray) -> float:
    """The accuracy of predicting the more frequent class everywhere."""
    y = np.asarray(label, float)
    return float(max(y.mean(), 1 - y.mean())) if len(y) else np.nan


def accuracy_thresholds(
    train: pd.DataFrame, val_predictions: Mapping[str, pd.DataFrame], balance: str = "weight"
) -> dict[str, dict[str, float]]:
    """The thresholds beside 0.5, per model: `prior`, `prior_threshold` of the training split's `train` part
    (label, weight: the rows the networks were fitted on), and `val`, `val_threshold` of the model's predictions
    on the validation scenes (label, p_success). None (empty) for `balance: subsample`: its kept train and val
    rows are drawn to 50 % successes, so neither shows the data's prior."""
    if balance == "subsample":
        return {}
    fit = train[train["part"] == "train"] if "part" in train else train
    prior = prior_threshold(fit["label"].to_numpy(), fit["weight"].to_numpy() if "weight" in fit else None)
    return {"prior": {m: prior for m in val_predictions},
            "val": {m: val_threshold(v["label"].to_numpy(), v["p_success"].to_numpy()) for m, v in val_predictions.items()}}  # fmt: skip


def prior_note(row: Mapping[str, Any]) -> str:
    """The report's words for a `confusions` row's prior-shifted accuracy ("" where it was not measured)."""
    if pd.isna(row.get("accuracy_prior", np.nan)):
        return ""
    return f"; prior-shifted threshold {row['threshold_prior']:.2f}: {100 * row['accuracy_prior']:.1f} %"


def source_order(df: pd.DataFrame) -> np.ndarray:
    """The source's own order: GM's likelihood rank where it has one (>= 0), else the candidate id."""
    cid = df["candidate_id"].to_numpy(float)
    if "rank" not in df:
        return cid
    rank = df["rank"].to_numpy(float)
    return np.where(np.isnan(rank) | (rank < 0), cid, rank)


def ranked(df: pd.DataFrame, score: np.ndarray) -> pd.DataFrame:
    """`df` with `position` (0 = first) in its scene by ascending `score` (ties: source order, candidate id)."""
    out = df.assign(_score=np.asarray(score, float), _order=source_order(df))
    out = out.sort_values(["scene_id", "_score", "_order", "candidate_id"], kind="stable")
    out["position"] = out.groupby("scene_id", sort=False).cumcount()
    return out.drop(columns=["_score", "_order"])


def rankings(
    test: pd.DataFrame,
    predictions: Mapping[str, pd.DataFrame],
    random: tuple[pd.DataFrame, pd.DataFrame] | None = None,
) -> dict[str, pd.DataFrame]:
    """method -> the ranked grasps of every test scene (columns scene_id, candidate_id, class_name, label,
    position). Methods: the dataset's source (`gm`, or `source` when it is not GM), one `gea<k>` per model,
    `random` when given (its counted grasps on the test dataset's scenes)."""
    base = test.copy()
    name = "gm" if (base["source"] == "gm").all() else "source"
    out = {name: ranked(base, source_order(base))}
    for model, pred in predictions.items():
        m = base.merge(pred[[*KEY, "p_success"]], on=KEY, how="left", validate="one_to_one")
        if m["p_success"].isna().any():
            raise ValueError(f"{model}: {int(m['p_success'].isna().sum())} test grasps have no prediction")
        out[ARCHITECTURE.get(model, model)] = ranked(m, -m["p_success"].to_numpy())
    if random is not None:
        r, c = random
        ex = r.merge(c[[k for k in c.columns if k not in r.columns or k in KEY]], on=KEY, how="left")
        ex = ex[counted(ex).to_numpy() & (ex["outcome"] != "dropped").to_numpy()]
        ex = ex[ex["scene_id"].isin(set(base["scene_id"]))].copy()
        ex["label"] = (ex["outcome"] == "success").astype(int)
        if "class_name" not in ex:
            ex = ex.merge(base[["scene_id", "class_name"]].drop_duplicates(), on="scene_id", how="left")
        out["random"] = ranked(ex, ex["candidate_id"].to_numpy(float))
    return out


def _rate(k: int, n: int, prefix: str) -> dict[str, float]:
    lo, hi = wilson(k, n)
    return {f"{prefix}successes": k, f"{prefix}scenes": n, f"{prefix}rate": k / n if n else np.nan,
            f"{prefix}lo": lo, f"{prefix}hi": hi}  # fmt: skip


def top_grasp(
    ranks: Mapping[str, pd.DataFrame], thesis: Mapping[str, tuple[int, int, float]] | None = None
) -> pd.DataFrame:
    """Per method: successes of the first-ranked grasp over the scenes, rate, 95 % Wilson interval, and the
    thesis's value beside it (`thesis`: method -> (successes, scenes, printed %))."""
    rows = []
    for method, df in ranks.items():
        top = df[df["position"] == 0]
        published = (thesis or {}).get(method)
        rows.append(
            {
                "method": method,
                **_rate(int(top["label"].sum()), len(top), "top_"),
                "thesis_top": published[2] / 100 if published else np.nan,
                "thesis_top_successes": published[0] if published else -1,
                "thesis_top_scenes": published[1] if published else -1,
            }
        )
    return pd.DataFrame(rows)


def rank_curve(ranks: Mapping[str, pd.DataFrame], max_rank: int | None = None) -> pd.DataFrame:
    """Figure 5.12: per method and rank r, the success rate of the r-th grasp over the scenes that have one."""
    rows = []
    for method, df in ranks.items():
        g = df.groupby("position")["label"].agg(["sum", "count"])
        for r, (k, n) in g.iterrows():
            if max_rank is not None and r > max_rank:
                break
            lo, hi = wilson(int(k), int(n))
            rows.append({"method": method, "rank": int(r), "successes": int(k), "scenes": int(n),
                         "rate": k / n, "lo": lo, "hi": hi})  # fmt: skip
    return pd.DataFrame(rows, columns=["method", "rank", "successes", "scenes", "rate", "lo", "hi"])


def per_class(ranks: Mapping[str, pd.DataFrame]) -> pd.DataFrame:
    """Top-grasp success per object class (and Total) and method, with Wilson intervals."""
    rows = []
    for method, df in ranks.items():
        top = df[df["position"] == 0]
        for cls, sub in [*sorted(top.groupby("class_name")), ("Total", top)]:
            rows.append({"method": method, "class_name": cls, **_rate(int(sub["label"].sum()), len(sub), "top_")})
    return pd.DataFrame(rows)


def confusions(
    test: pd.DataFrame,
    predictions: Mapping[str, pd.DataFrame],
    threshold: float = 0.5,
    thesis: pd.DataFrame | None = None,
    thresholds: Mapping[str, Mapping[str, float]] | None = None,
) -> pd.DataFrame:
    """Per model: Tables 5.3-5.4 counts, recalls and accuracy on the test grasps, the thesis's (`thesis`: one row
    per method with recall_success, recall_failure, accuracy) beside them; the test grasps' majority-class rate
    (`majority`), and per entry of `thresholds` (name -> model -> threshold, e.g. `prior`, `val`) the accuracy
    there (`accuracy_<name>`, `threshold_<name>`)."""
    thesis = _by_method(thesis)
    rows = []
    for model, pred in predictions.items():
        m = test[[*KEY, "label"]].merge(pred[[*KEY, "p_success"]], on=KEY, how="left", validate="one_to_one")
        method = ARCHITECTURE.get(model, model)
        p = m["p_success"].fillna(0.0)
        row = {"model": model, "method": method, **confusion(m["label"], p, threshold)}
        row["majority"] = majority_rate(m["label"])
        for name, by_model in (thresholds or {}).items():
            t = float(by_model[model])
            row |= {f"threshold_{name}": t, f"accuracy_{name}": confusion(m["label"], p, t)["accuracy"]}
        for k in ("recall_success", "recall_failure", "accuracy"):
            row[f"thesis_{k}"] = float(thesis.loc[method, k]) if method in thesis.index else np.nan
        rows.append(row)
    return pd.DataFrame(rows)


def evaluate(
    test: pd.DataFrame,
    predictions: Mapping[str, pd.DataFrame],
    random: tuple[pd.DataFrame, pd.DataFrame] | None = None,
    threshold: float = 0.5,
    thesis: Mapping[str, Any] | None = None,
    thresholds: Mapping[str, Mapping[str, float]] | None = None,
) -> dict[str, pd.DataFrame]:
    """All of the module docstring's tables: confusion, top_grasp, rank_curve, per_class; and `simulation`, one
    headline row per method (top-grasp columns, and for the networks the confusion columns). `thesis`: the
    published values set beside them, {"top_grasp": ..., "confusion": ...} as `top_grasp` and `confusions` take;
    `thresholds`: the extra accuracy thresholds per model, as `confusions` takes them."""
    thesis = thesis or {}
    ranks = rankings(test, predictions, random)
    conf = confusions(test, predictions, threshold, thesis.get("confusion"), thresholds)
    top = top_grasp(ranks, thesis.get("top_grasp"))
    sim = top.merge(conf.drop(columns=["model"]), on="method", how="left")
    return {
        "simulation": sim,
        "confusion": conf,
        "top_grasp": top,
        "rank_curve": rank_curve(ranks),
        "per_class": per_class(ranks),
    }


# ----------------------------------------------------------------------------------------------
# Views: Markdown and figures
# ----------------------------------------------------------------------------------------------
def _pct(v: float) -> str:
    return "-" if pd.isna(v) else f"{100 * v:.1f}"


def _by_method(thesis: pd.DataFrame | None) -> pd.DataFrame:
    return pd.DataFrame(index=pd.Index([], name="method")) if thesis is None else thesis.set_index("method")


def confusion_markdown(conf: pd.DataFrame, thesis: pd.DataFrame | None = None, source: str = "") -> list[str]:
    """One table per model in the layout of Tables 5.3-5.4 (counts, then row percentages), the thesis's
    (`thesis` as `confusions` takes it, printed from `source`) beside."""
    thesis = _by_method(thesis)
    out = []
    for _, r in conf.iterrows():
        gts, gtf = r["gts_ps"] + r["gts_pf"], r["gtf_ps"] + r["gtf_pf"]
        pct = lambda a, b: "-" if b == 0 else f"{100 * a / b:.0f}%"  # noqa: E731
        lines = [f"### {r['method'].upper()} ({r['model']}): Table {TABLE_FORM.get(r['method'], '5.3-5.4')} form",
                 "", "| | # PS | # PF | % PS | % PF |", "| --- | --- | --- | --- | --- |",
                 f"| GTS | {r['gts_ps']} | {r['gts_pf']} | {pct(r['gts_ps'], gts)} | {pct(r['gts_pf'], gts)} |",
                 f"| GTF | {r['gtf_ps']} | {r['gtf_pf']} | {pct(r['gtf_ps'], gtf)} | {pct(r['gtf_pf'], gtf)} |",
                 "", f"Accuracy {_pct(r['accuracy'])} % over {r['grasps']} test grasps."]  # fmt: skip
        if "majority" in r:
            extra = [f"{ACCURACY_NAMES.get(c[9:], c[9:])} (threshold {r['threshold_' + c[9:]]:.3f}) "
                     f"{_pct(r[c])} %" for c in conf.columns if c.startswith("accuracy_")]  # fmt: skip
            lines.append(f"Majority-class rate {_pct(r['majority'])} %" + "".join(f"; {e}" for e in extra) + ".")
        if r["method"] in thesis.index:
            t = thesis.loc[r["method"]]
            lines.append(f"Thesis: recalls {_pct(t['recall_success'])} % / {_pct(t['recall_failure'])} %, "
                         f"accuracy {_pct(t['accuracy_printed'])} % ({source}).")  # fmt: skip
        out += [*lines, ""]
    return out


def top_markdown(top: pd.DataFrame) -> pd.DataFrame:
    rows = []
    for _, r in top.iterrows():
        ts = "-" if r["thesis_top_scenes"] < 0 else f"{r['thesis_top_successes']}/{r['thesis_top_scenes']}"
        rows.append({
            "method": r["method"],
            "top-grasp success % (95 % CI)": f"{_pct(r['top_rate'])} ({_pct(r['top_lo'])}-{_pct(r['top_hi'])})",
            "n": f"{int(r['top_successes'])}/{int(r['top_scenes'])}",
            "thesis %": _pct(r["thesis_top"]),
            "thesis n": ts,
        })  # fmt: skip
    return pd.DataFrame(rows)


def rank_figure(curve: pd.DataFrame, max_rank: int = 20):
    """Figure 5.12: grasp success rate against rank, one line per ranking, Wilson bands."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    for method, c in curve.groupby("method", sort=False):
        c = c[c["rank"] <= max_rank]
        ax.plot(c["rank"] + 1, c["rate"], marker="o", ms=3, label=method.upper())
        ax.fill_between(c["rank"] + 1, c["lo"], c["hi"], alpha=0.15)
    ax.set_xlabel("rank in the scene (1 = top)")
    ax.set_ylabel("grasp success rate (test scenes)")
    ax.set_ylim(0, 1)
    ax.set_title("Figure 5.12 counterpart: success against rank (95 % Wilson bands)")
    ax.legend()
    fig.tight_layout()
    return fig


def per_class_figure(pc: pd.DataFrame):
    """Top-grasp success per class, one bar per method, Wilson intervals."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    classes = list(dict.fromkeys(pc["class_name"]))
    methods = list(dict.fromkeys(pc["method"]))
    x = np.arange(len(classes))
    w = 0.8 / max(len(methods), 1)
    fig, ax = plt.subplots(figsize=(max(6, 0.6 * len(classes) + 2), 4))
    for i, m in enumerate(methods):
        sub = pc[pc["method"] == m].set_index("class_name").reindex(classes)
        v = sub["top_rate"].to_numpy(float)
        err = np.abs(np.vstack([v - sub["top_lo"].to_numpy(float), sub["top_hi"].to_numpy(float) - v]))
        ax.bar(x - 0.4 + (i + 0.5) * w, np.nan_to_num(v), w, yerr=np.nan_to_num(err), capsize=2, label=m.upper())
    ax.set_xticks(x, classes, rotation=45, ha="right")
    ax.set_ylim(0, 1)
    ax.set_ylabel("top-grasp success")
    ax.set_title("Top-ranked grasp success per class (test scenes)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def learning_curve_figure(metrics: pd.DataFrame, title: str = ""):
    """Per-epoch training and validation loss (left) and accuracy / validation recalls (right)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(9, 3.5))
    for col in ("train_loss", "val_loss"):
        if col in metrics:
            a.plot(metrics["epoch"], metrics[col], marker="o", ms=3, label=col)
    for col in ("train_acc", "val_acc", "val_recall_success", "val_recall_failure"):
        if col in metrics:
            b.plot(metrics["epoch"], metrics[col], marker="o", ms=3, label=col)
    a.set_xlabel("epoch")
    a.set_ylabel("weighted cross-entropy (Eq. 5.9)")
    b.set_xlabel("epoch")
    b.set_ylim(0, 1)
    a.legend(fontsize=7)
    b.legend(fontsize=7)
    fig.suptitle(title or "learning curve")
    fig.tight_layout()
    return fig
