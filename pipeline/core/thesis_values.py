"""The thesis's published numbers that the report puts beside the regenerated ones, each with where it is printed.

One table (`VALUES`, `table()`): section, thesis table or figure, key, value, unit, what it is. Part I: Tables
3.1-3.5 and the OR-grouping numbers of 3.4.4 (the growth experiments of 3.4.1-3.4.3 are figures without printed
numbers, so their claim, sub-linear growth against the linear baseline, is what the report checks). Part II: Table
5.2 (kept in `pipeline.grasping.thesis_values`, its names unchanged, and joined here), the simulated evaluation of
5.5 (Tables 5.3, 5.4 and the top-grasp rates in its text), and the robot trial of 5.6 (Table 5.5, in
`pipeline.grasping.mcnemar`).
"""

from __future__ import annotations

import pandas as pd

from pipeline.grasping import thesis_values as TV52

# (section, table, key, value, unit, description)
VALUES: list[tuple[str, str, str, float, str, str]] = [
    # 3.4.4: OR-node grouping on the 20-class 3D object silhouettes
    ("3.4.4", "text", "or_top1_without", 24.9, "%", "top-1 classification without OR grouping"),
    ("3.4.4", "text", "or_top1_with", 29.5, "%", "top-1 classification with OR grouping"),
    ("3.4.4", "text", "or_top5_without", 60.7, "%", "top-5 classification without OR grouping"),
    ("3.4.4", "text", "or_top5_with", 72.1, "%", "top-5 classification with OR grouping"),
    # 3.4.5: retrieval (Tools-40 top-k counts of 40; bullseye on Tools-35 and Myth)
    ("3.4.5", "Table 3.1", "tools40_top1", 37 / 40 * 100, "%", "CHOP Top 1 on Tools-40 (37/40)"),
    ("3.4.5", "Table 3.1", "tools40_top2", 35 / 40 * 100, "%", "CHOP Top 2 on Tools-40 (35/40)"),
    ("3.4.5", "Table 3.1", "tools40_top3", 35 / 40 * 100, "%", "CHOP Top 3 on Tools-40 (35/40)"),
    ("3.4.5", "Table 3.1", "tools40_top4", 29 / 40 * 100, "%", "CHOP Top 4 on Tools-40 (29/40)"),
    ("3.4.5", "Table 3.2", "bullseye_tools35", 87.86, "%", "CHOP bullseye on Tools-35"),
    ("3.4.5", "Table 3.2", "bullseye_myth", 93.33, "%", "CHOP bullseye on Myth"),
    # 3.5: classification
    ("3.5.1", "Table 3.3", "chop_convex", 84.15, "%", "CHOP on Convex Shapes (CS)"),
    ("3.5.1", "Table 3.3", "chop_mnist_rot", 90.16, "%", "CHOP on MNIST-Rotation (M-R)"),
    ("3.5.1", "Table 3.3", "chop_mnist_rbi", 77.15, "%", "CHOP on MNIST-RBI (M-RBI)"),
    ("3.5.1", "Table 3.3", "dbn3_convex", 81.37, "%", "DBN-3 on CS"),
    ("3.5.1", "Table 3.3", "dbn3_mnist_rot", 87.70, "%", "DBN-3 on M-R"),
    ("3.5.1", "Table 3.3", "dbn3_mnist_rbi", 71.49, "%", "DBN-3 on M-RBI"),
    ("3.5.2", "Table 3.4", "chop_butterfly", 66.17, "%", "CHOP on the Butterfly dataset (+- 2.3)"),
    ("3.5.3", "Table 3.5", "chop_animals", 85.9, "%", "CHOP on the Animals dataset (+- 2.4)"),
    ("3.5.3", "Table 3.5", "nnsvm_animals", 84.30, "%", "NN-SVM on Animals (+- 1.0)"),
]


def table() -> pd.DataFrame:
    """Every published value: section, table, key, value, unit, description (Table 5.2 per class included)."""
    rows = list(VALUES)
    for cls, (avg, top) in TV52.TABLE_5_2.items():
        rows.append(("5.5", "Table 5.2", f"gm_average_{cls}", avg, "%", f"GM average grasp success, {cls}"))
        rows.append(("5.5", "Table 5.2", f"gm_top_{cls}", top, "%", f"GM top-ranked grasp success, {cls}"))
    # 5.5, the simulated evaluation: accuracies, top grasps (text after Table 5.2), recalls (Tables 5.3, 5.4)
    for m, acc in TV52.ACCURACY.items():
        rows.append(("5.5", "text", f"{m}_accuracy", 100 * acc, "%", f"{m.upper()} success-prediction accuracy"))
    for m, (k, n, printed) in TV52.TOP_GRASP.items():
        rows.append(("5.5", "text", f"{m}_top", printed, "%", f"{m.upper()} top grasp success ({k}/{n} scenes)"))
    for _, c in TV52.confusion_tables().iterrows():
        table_no = "Table 5.3" if c["method"] == "gea1" else "Table 5.4"
        for what in ("success", "failure"):
            value = round(100 * c[f"recall_{what}"])  # printed as whole per cent
            rows.append(
                (
                    "5.5",
                    table_no,
                    f"{c['method']}_recall_{what}",
                    value,
                    "%",
                    "recall of " + ("successes" if what == "success" else "failures"),
                )
            )
    # 5.6, the robot trial (Table 5.5)
    for m, rate in TV52.TABLE_5_5_RATES.items():
        rows.append(
            ("5.6", "Table 5.5", f"trial_{m}", 100 * rate, "%", f"{m.upper()} success, {TV52.TABLE_5_5_SCENES} scenes")
        )
    for (first, second), p in TV52.TABLE_5_5_P.items():
        (_, b), (c, _) = TV52.TABLE_5_5[(first, second)]
        rows.append(("5.6", "Table 5.5", f"p_{first}_{second}", p, "p", f"two-tailed McNemar, b = {b}, c = {c}"))
    return pd.DataFrame(rows, columns=["section", "table", "key", "value", "unit", "description"])


def value(key: str) -> float:
    """One published value by key."""
    t = table()
    hit = t.loc[t["key"] == key, "value"]
    if hit.empty:
        raise KeyError(f"no thesis value {key!r}")
    return float(hit.iloc[0])
