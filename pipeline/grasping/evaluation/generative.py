"""The Table 5.2 counterpart (Section 5.5): per object class, the average and the top-ranked grasp success of GM in
simulation, with the random source beside it on the same scenes, and the thesis's numbers.

- Counted grasps: the rollout's `counted` column where it has one (not unstable, no table collision, no contact
  at waypoint 0); older rollout tables: not unstable and no table collision. "The grasps which result in
  collisions with the table are ignored" (5.5).
- Average: successes / counted grasps of the class.
- Top-ranked: per scene, the counted executed candidate with the best rank (GM: its likelihood `rank`; random:
  its first candidate, the lowest `candidate_id`); a scene with no counted candidate has no top grasp.
- 95 % Wilson intervals (`pipeline.core.stats.wilson`); a Total row over all classes.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pandas as pd

from pipeline.core.stats import wilson


def counted(rollouts: pd.DataFrame) -> pd.Series:
    """Which rollouts enter success statistics (module docstring)."""
    if "counted" in rollouts:
        return rollouts["counted"].astype(bool)
    keep = (rollouts["outcome"] != "unstable") & ~rollouts["table_collision"].astype(bool)
    if "start_contact" in rollouts:
        keep &= ~rollouts["start_contact"].astype(bool)
    return keep


def executed(rollouts: pd.DataFrame, candidates: pd.DataFrame) -> pd.DataFrame:
    """Rollouts joined with their candidates' rank (GM's `rank`, else the candidate id), counted flag added."""
    cand = candidates[["scene_id", "candidate_id"]].copy()
    cand["order"] = candidates["rank"] if "rank" in candidates else candidates["candidate_id"]
    out = rollouts.merge(cand, on=["scene_id", "candidate_id"], how="left", validate="one_to_one")
    out["counted"] = counted(out).to_numpy()
    out["success"] = out["outcome"] == "success"
    return out


def top_ranked(ex: pd.DataFrame) -> pd.DataFrame:
    """Per scene, the counted rollout with the best (lowest) order."""
    c = ex[ex["counted"]].sort_values(["scene_id", "order"], kind="stable")
    return c.drop_duplicates("scene_id", keep="first")


def _rates(ex: pd.DataFrame, prefix: str) -> dict:
    top = top_ranked(ex)
    n, k = int(ex["counted"].sum()), int(ex.loc[ex["counted"], "success"].sum())
    nt, kt = len(top), int(top["success"].sum())
    (a_lo, a_hi), (t_lo, t_hi) = wilson(k, n), wilson(kt, nt)
    return {
        f"{prefix}_executed": len(ex),
        f"{prefix}_ignored": int((~ex["counted"]).sum()),
        f"{prefix}_counted": n,
        f"{prefix}_successes": k,
        f"{prefix}_average": k / n if n else np.nan,
        f"{prefix}_average_lo": a_lo,
        f"{prefix}_average_hi": a_hi,
        f"{prefix}_top_scenes": nt,
        f"{prefix}_top_successes": kt,
        f"{prefix}_top": kt / nt if nt else np.nan,
        f"{prefix}_top_lo": t_lo,
        f"{prefix}_top_hi": t_hi,
    }


def evaluate(
    sources: Mapping[str, tuple[pd.DataFrame, pd.DataFrame]],
    same_scenes: bool = True,
    thesis: pd.DataFrame | None = None,
) -> pd.DataFrame:
    """One row per class (+ Total): for each source name -> (rollouts, candidates), the `_rates` columns; the
    thesis's Table 5.2 (`thesis`: class_name, thesis_average, thesis_top) beside them. `same_scenes`: only scenes
    every source executed grasps on."""
    ex = {name: executed(r, c) for name, (r, c) in sources.items()}
    if same_scenes and ex:
        common = set.intersection(*(set(e["scene_id"]) for e in ex.values()))
        ex = {name: e[e["scene_id"].isin(common)] for name, e in ex.items()}
    classes = sorted(set().union(*(set(e["class_name"]) for e in ex.values()))) if ex else []
    rows = []
    for cls in [*classes, "Total"]:
        row: dict = {"class_name": cls}
        for name, e in ex.items():
            sub = e if cls == "Total" else e[e["class_name"] == cls]
            row["scenes"] = max(row.get("scenes", 0), int(sub["scene_id"].nunique()))
            row.update(_rates(sub, name))
        rows.append(row)
    out = pd.DataFrame(rows)
    return out if thesis is None else out.merge(thesis, on="class_name", how="left")


def markdown_view(table: pd.DataFrame, sources: tuple[str, ...] = ("gm", "random")) -> pd.DataFrame:
    """Percentages with intervals, for the Markdown view."""

    def pct(r, key):
        v = r[key]
        return "-" if pd.isna(v) else f"{100 * v:.1f} ({100 * r[key + '_lo']:.1f}-{100 * r[key + '_hi']:.1f})"

    rows = []
    for _, r in table.iterrows():
        row = {"class": r["class_name"], "scenes": int(r["scenes"])}
        for s in sources:
            if f"{s}_counted" not in r:
                continue
            row[f"{s} average % (95 % CI)"] = pct(r, f"{s}_average")
            row[f"{s} n"] = f"{int(r[f'{s}_successes'])}/{int(r[f'{s}_counted'])}"
            row[f"{s} top % (95 % CI)"] = pct(r, f"{s}_top")
            row[f"{s} top n"] = f"{int(r[f'{s}_top_successes'])}/{int(r[f'{s}_top_scenes'])}"
        for k in ("thesis_average", "thesis_top"):
            row[f"{k.replace('_', ' ')} %"] = "-" if pd.isna(r[k]) else f"{100 * r[k]:.1f}"
        rows.append(row)
    return pd.DataFrame(rows)


def figure(table: pd.DataFrame, sources: tuple[str, ...] = ("gm", "random")):
    """Bar chart: average and top-ranked success per class for each source, with Wilson intervals, and the
    thesis's GM values as markers."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sources = tuple(s for s in sources if f"{s}_average" in table)
    bars = [(s, k) for s in sources for k in ("average", "top")]
    x = np.arange(len(table))
    w = 0.8 / max(len(bars), 1)
    fig, ax = plt.subplots(figsize=(max(6, 0.8 * len(table) + 2), 4))
    for i, (s, k) in enumerate(bars):
        v = table[f"{s}_{k}"].to_numpy(float)
        err = np.abs(np.vstack([v - table[f"{s}_{k}_lo"], table[f"{s}_{k}_hi"] - v]))
        ax.bar(x - 0.4 + (i + 0.5) * w, np.nan_to_num(v), w, yerr=np.nan_to_num(err), capsize=2, label=f"{s} {k}")
    ax.scatter(x, table["thesis_average"], marker="_", s=200, c="k", label="thesis GM average")
    ax.scatter(x, table["thesis_top"], marker="x", c="k", label="thesis GM top")
    ax.set_xticks(x, table["class_name"], rotation=45, ha="right")
    ax.set_ylim(0, 1)
    ax.set_ylabel("grasp success (table collisions ignored)")
    ax.set_title("Table 5.2 counterpart: GM vs random on the test scenes (95 % Wilson intervals)")
    ax.legend(fontsize=7, ncol=3)
    fig.tight_layout()
    return fig
