"""Where GM's grasps fail, class by class and type by type, beside the random source on the same test scenes (the
measurement behind Table 5.2's gap; Sections 5.3.3 and 5.5).

Per (source, class, grasp type), with "all" rows over the types of a class, over the classes of a type, and a
Total:

- `executed`: the source's rollouts; `table_contact`: those that touched the table (5.5 ignores them), their share
  `table_contact_share`; `counted`, `successes`, `success` with its 95 % Wilson interval (`pipeline.core.stats`);
- the oracle: `oracle_scenes` (scenes with a counted grasp of the row) and `oracle` (the share of those where any
  counted grasp of the row succeeded: the best a perfect ranking could pick);
- the failure split of the counted failures, one reason each, in the order of the grasp's phases (`FAILURES`):
  `no_contact`, no hand-object contact at the end of the closing (5.3.3's "fails to grasp"); `off_table`, the
  object left the table (`dropped`); `slipped_in_lift`, held at the closing but below the success height at the
  end of the lift; `lost_in_hold`, lifted but lost (slid, let go) during the hold; each as a count and as
  `<reason>_share` of the counted failures;
- `pushed`: counted failures whose object moved more than `PUSH_M` while the fingers closed (across reasons).

Rollout tables with the closing's columns (`contacts_close`, `close_push_m`, `lift_end_gain_m`) give the split
exactly; older ones derive it from `ended` (early exit: `empty_hand` / `not_lifted` / `lost_in_hold`) and, for grasps
that ran their full length, the end-of-hold height (`lift_gain_m` below the success height: slipped in the lift);
`pushed` is then NaN.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pandas as pd

from pipeline.core.stats import wilson
from pipeline.grasping.evaluation import generative as GE

FAILURES = ("no_contact", "off_table", "slipped_in_lift", "lost_in_hold")
#: 1 cm: a firm closing moves the object by millimetres (a held can: < 1 cm, tests/sim/test_early_exit.py).
PUSH_M = 0.01
ALL = "all"


def failure_reason(rollouts: pd.DataFrame, need: float) -> pd.Series:
    """Per rollout: "success", "ignored" (not counted) or its failure reason (`FAILURES`, module docstring).
    `need`: the success height gain (success_fraction x lift_height)."""
    r = rollouts
    counted = GE.counted(r).to_numpy()
    success = (r["outcome"] == "success").to_numpy()
    if "contacts_close" in r:
        empty = r["contacts_close"].to_numpy() == 0
        low = ~(r["lift_end_gain_m"].to_numpy(float) >= need)
    else:  # older tables: early exit's reason, else the end-of-hold height
        ended = r["ended"].to_numpy(str)
        empty = ended == "empty_hand"
        low = (ended == "not_lifted") | ((ended == "") & ~(r["lift_gain_m"].to_numpy(float) >= need))
    dropped = (r["outcome"] == "dropped").to_numpy()
    why = np.select([~counted, success, empty, dropped, low], ["ignored", "success", *FAILURES[:3]], FAILURES[3])
    return pd.Series(why, index=r.index, dtype=object)


def _row(sub: pd.DataFrame) -> dict:
    n, k = int(sub["counted"].sum()), int(sub["success"].sum())
    lo, hi = wilson(k, n)
    fails = sub[sub["reason"].isin(FAILURES)]
    nf = len(fails)
    per_scene = sub[sub["counted"]].groupby("scene_id")["success"].any()
    row = {"executed": len(sub), "table_contact": int(sub["table_collision"].sum()), "counted": n, "successes": k,
           "success": k / n if n else np.nan, "success_lo": lo, "success_hi": hi,
           "oracle_scenes": len(per_scene), "oracle": per_scene.mean() if len(per_scene) else np.nan,
           "failures": nf}  # fmt: skip
    row["table_contact_share"] = row["table_contact"] / len(sub) if len(sub) else np.nan
    for f in FAILURES:
        row[f] = int((fails["reason"] == f).sum())
        row[f"{f}_share"] = row[f] / nf if nf else np.nan
    push = fails["close_push_m"].to_numpy(float) if "close_push_m" in fails else np.full(nf, np.nan)
    row["pushed"] = int((push > PUSH_M).sum()) if nf and np.isfinite(push).all() else np.nan
    row["pushed_share"] = row["pushed"] / nf if nf and not pd.isna(row["pushed"]) else np.nan
    return row


def failure_table(sources: Mapping[str, pd.DataFrame], need: float, same_scenes: bool = True) -> pd.DataFrame:
    """Long table: one row per (source, class_name, grasp_type), the "all" rows and a Total (module docstring).
    `sources`: name -> rollouts (with class_name, grasp_type); `same_scenes`: only scenes every source executed."""
    ex = {}
    for name, r in sources.items():
        e = r.copy()
        e["counted"] = GE.counted(e).to_numpy()
        e["success"] = (e["outcome"] == "success").to_numpy() & e["counted"]
        e["reason"] = failure_reason(e, need).to_numpy()
        ex[name] = e
    if same_scenes and ex:
        common = set.intersection(*(set(e["scene_id"]) for e in ex.values()))
        ex = {n: e[e["scene_id"].isin(common)] for n, e in ex.items()}
    rows = []
    for name, e in ex.items():
        groups = [(c, t, g) for (c, t), g in e.groupby(["class_name", "grasp_type"])]
        groups += [(c, ALL, g) for c, g in e.groupby("class_name")]
        groups += [(ALL, t, g) for t, g in e.groupby("grasp_type")]
        groups.append(("Total", ALL, e))
        rows += [{"source": name, "class_name": c, "grasp_type": t, "scenes": g["scene_id"].nunique(), **_row(g)}
                 for c, t, g in groups]  # fmt: skip
    return pd.DataFrame(rows)


def _pct(v: float) -> str:
    return "-" if pd.isna(v) else f"{100 * v:.0f}"


def markdown_views(table: pd.DataFrame, thesis: pd.DataFrame | None = None) -> dict[str, pd.DataFrame]:
    """Three views: per class (types pooled; the thesis's Table 5.2 beside), per type (classes pooled), and every
    (class, type) with counted grasps. Percentages; failure shares of the counted failures."""

    def view(t: pd.DataFrame, key: str) -> pd.DataFrame:
        out = []
        for _, r in t.iterrows():
            row = {key: r[key] if key != "class x type" else f"{r['class_name']} / {r['grasp_type']}",
                   "source": r["source"], "n": f"{int(r['successes'])}/{int(r['counted'])}",
                   "success % (95 % CI)": f"{_pct(r['success'])} ({_pct(r['success_lo'])}-{_pct(r['success_hi'])})",
                   "oracle %": _pct(r["oracle"]), "table contact %": _pct(r["table_contact_share"])}  # fmt: skip
            row.update({f"{f.replace('_', ' ')} %": _pct(r[f"{f}_share"]) for f in FAILURES})
            row["pushed >1 cm %"] = _pct(r["pushed_share"])
            if thesis is not None and key == "class_name":
                th = thesis.set_index("class_name").reindex([r["class_name"]])
                row["thesis avg / top %"] = (f"{_pct(th['thesis_average'].iloc[0])} / "
                                             f"{_pct(th['thesis_top'].iloc[0])}")  # fmt: skip
            out.append(row)
        return pd.DataFrame(out)

    by = ["class_name", "source"]
    classes = table[(table.grasp_type == ALL)].sort_values(by, key=lambda s: s.replace("Total", "~"))
    types = table[(table.class_name == ALL)].sort_values(["grasp_type", "source"])
    cells = table[(table.class_name != ALL) & (table.grasp_type != ALL) & (table.class_name != "Total")]
    cells = cells[cells.counted > 0].sort_values(["class_name", "grasp_type", "source"])
    return {"per class": view(classes, "class_name"), "per grasp type": view(types, "grasp_type"),
            "per class and type": view(cells, "class x type")}  # fmt: skip


def figure(table: pd.DataFrame):
    """Stacked shares of the counted grasps per class and per type, one bar per source: success, then each failure
    reason; the oracle as a marker."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sources = list(dict.fromkeys(table["source"]))
    parts = [("class_name", table[(table.grasp_type == ALL)]), ("grasp_type", table[(table.class_name == ALL)])]
    fig, axes = plt.subplots(2, 1, figsize=(14, 8))
    colours = ["tab:green", "tab:grey", "tab:red", "tab:orange", "tab:purple"]
    for ax, (key, t) in zip(axes, parts, strict=True):
        names = sorted(set(t[key]), key=lambda s: (s == "Total", s))
        x = np.arange(len(names))
        w = 0.8 / len(sources)
        for i, s in enumerate(sources):
            sub = t[t.source == s].set_index(key).reindex(names)
            n = sub["counted"].to_numpy(float)
            shares = [sub["successes"].to_numpy(float) / n] + [sub[f].to_numpy(float) / n for f in FAILURES]
            bottom = np.zeros(len(names))
            xs = x - 0.4 + (i + 0.5) * w
            for j, (v, c) in enumerate(zip(shares, colours, strict=True)):
                v = np.nan_to_num(v)
                label = ["success", *FAILURES][j] if i == 0 else None
                ax.bar(xs, v, w, bottom=bottom, color=c, alpha=1.0 if i == 0 else 0.55, label=label,
                       edgecolor="k", linewidth=0.3)  # fmt: skip
                bottom += v
            ax.scatter(xs, sub["oracle"], marker="v", c="k", s=14, label="oracle (any in scene)" if i == 0 else None)
        ax.set_xticks(x, names, rotation=45, ha="right", fontsize=8)
        ax.set_ylim(0, 1.22)  # room for the legend above the bars
        ax.set_ylabel("share of counted grasps")
        ax.set_title(f"per {key.replace('_', ' ')}: " + " | ".join(f"bar {i + 1}: {s}" for i, s in enumerate(sources)),
                     fontsize=9)  # fmt: skip
    axes[0].legend(fontsize=7, ncol=6, loc="upper left")
    fig.tight_layout()
    return fig
