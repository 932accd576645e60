"""The thesis's published numbers, each with where it is printed: the one place for them.

Regenerated tables are set beside them by the stages that compute those tables (the workflow hands the values in)
and by the report. `table()` gives them all as one data table (section, thesis table or figure, key, value, unit,
what it is); `value(key)` one of them.

- Part I: Tables 3.1-3.5 and the OR-grouping numbers of 3.4.4 (the growth experiments of 3.4.1-3.4.3 are figures
  without printed numbers, so their claim, sub-linear growth against the linear baseline, is what the report checks).
- Part II: Table 5.2 (GM per class, Section 5.5: "The average and top grasp performances of the Generative Model
  (GM) on simulated, unbalanced data", per class (average %, top-ranked %), table collisions ignored, printed as
  "average - top"; Teapot reads 26.9 - 23.9 %, top below average, copied as printed); the simulated evaluation of
  5.5 (Tables 5.3, 5.4 and the top-grasp rates in its text); the robot trial of 5.6 (Table 5.5).
"""

from __future__ import annotations

import pandas as pd

TABLE_5_2_SOURCE = "thesis Section 5.5, Table 5.2"

#: class -> (average %, top %)
TABLE_5_2: dict[str, tuple[float, float]] = {
    "bottle": (35.5, 47.7),
    "bowl": (26.4, 61.2),
    "box": (16.5, 30.1),
    "can": (41.4, 92.6),
    "cup": (44.7, 59.9),
    "fork": (59.6, 68.1),
    "pan": (37.9, 57.3),
    "plate": (50.2, 95.5),
    "scissors": (62.7, 69.9),
    "shaker": (47.3, 53.3),
    "spatula": (57.4, 65.7),
    "spoon": (63.4, 82.4),
    "teacup": (48.2, 91.2),
    "teapot": (26.9, 23.9),
    "jug": (24.9, 43.9),
    "knife": (58.3, 65.0),
    "mug": (40.7, 80.9),
    "funnel": (52.3, 65.9),
    "ball": (28.0, 82.8),
    "dustpan": (60.1, 78.8),
    "Total": (45.8, 63.2),
}


def table_5_2() -> pd.DataFrame:
    """Table 5.2 as a frame: class_name, thesis_average, thesis_top (fractions, not %)."""
    return pd.DataFrame(
        [(k, a / 100, t / 100) for k, (a, t) in TABLE_5_2.items()],
        columns=["class_name", "thesis_average", "thesis_top"],
    )


# Section 5.5, Tables 5.3 (GEA1) and 5.4 (GEA2), "Grasp success predictions": 86,130 test grasps in 1,561 scenes.
# Rows GTS / GTF (ground-truth success / failure), columns PS / PF (predicted success / failure), counts as printed.
CONFUSION_SOURCE = "thesis Section 5.5, Tables 5.3 (GEA1) and 5.4 (GEA2)"
CONFUSION: dict[str, dict[str, int]] = {
    "gea1": {"gts_ps": 35701, "gts_pf": 6472, "gtf_ps": 16075, "gtf_pf": 27882},
    "gea2": {"gts_ps": 35141, "gts_pf": 7032, "gtf_ps": 12058, "gtf_pf": 31899},
}
#: Section 5.5 text: "The success prediction accuracy of GEA1 is 73.8% on the test data, while GEA2 achieves 77.8%."
ACCURACY: dict[str, float] = {"gea1": 0.738, "gea2": 0.778}
#: Section 5.5 text: the top-ranked grasp succeeded in 1087/1561 (GM, 69.6 %), 1300/1561 (GEA1, 83.3 %) and
#: 1389/1561 (GEA2, printed "90%"; 89.0 % by the counts) of the test scenes.
TOP_GRASP_SOURCE = "thesis Section 5.5 (text after Table 5.2)"
TOP_GRASP: dict[str, tuple[int, int, float]] = {  # method -> (successes, scenes, printed %)
    "gm": (1087, 1561, 69.6),
    "gea1": (1300, 1561, 83.3),
    "gea2": (1389, 1561, 90.0),
}


def confusion_tables() -> pd.DataFrame:
    """Tables 5.3-5.4 as rows: method, the four counts, recall of successes and failures, accuracy (fractions)."""
    rows = []
    for method, c in CONFUSION.items():
        gts, gtf = c["gts_ps"] + c["gts_pf"], c["gtf_ps"] + c["gtf_pf"]
        rows.append(
            {
                "method": method,
                **c,
                "recall_success": c["gts_ps"] / gts,
                "recall_failure": c["gtf_pf"] / gtf,
                "accuracy": (c["gts_ps"] + c["gtf_pf"]) / (gts + gtf),
                "accuracy_printed": ACCURACY[method],
            }
        )
    return pd.DataFrame(rows)


#: Table 5.5 (Section 5.6, the robot trial): (row method, GM) -> [[both succeed, row succeeds GM fails], [row fails
#: GM succeeds, both fail]], and the printed success rates and two-tailed McNemar p-values.
TABLE_5_5_SOURCE = "thesis Section 5.6, Table 5.5"
TABLE_5_5 = {
    ("gea1", "gm"): [[23, 15], [5, 6]],
    ("gea2", "gm"): [[23, 14], [5, 7]],
}
TABLE_5_5_P = {("gea1", "gm"): 0.0442, ("gea2", "gm"): 0.0665}
TABLE_5_5_RATES = {"gm": 0.571, "gea1": 0.776, "gea2": 0.755}
TABLE_5_5_SCENES = 49
#: the discordant shares (p10, p01) of GEA1 vs GM in Table 5.5, the effect the trial's power is planned for
TABLE_5_5_EFFECT = (15 / TABLE_5_5_SCENES, 5 / TABLE_5_5_SCENES)


def simulated_evaluation() -> dict:
    """What the simulated evaluation sets beside its tables: top-grasp rates, Tables 5.3-5.4 and their source."""
    return {"top_grasp": TOP_GRASP, "confusion": confusion_tables(), "source": CONFUSION_SOURCE}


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
    # 3.5: classification; Table 3.3's five rows (DBN-3 [112], DAE-2, CAE-2, mDAE-2 [27], CHOP)
    ("3.5.1", "Table 3.3", "chop_convex", 84.15, "%", "CHOP on Convex Shapes (CS)"),
    ("3.5.1", "Table 3.3", "chop_mnist_rot", 90.16, "%", "CHOP on MNIST-Rotation (M-R)"),
    ("3.5.1", "Table 3.3", "chop_mnist_rbi", 77.15, "%", "CHOP on MNIST-RBI (M-RBI)"),
    ("3.5.1", "Table 3.3", "dbn3_convex", 81.37, "%", "DBN-3 on CS"),
    ("3.5.1", "Table 3.3", "dbn3_mnist_rot", 87.70, "%", "DBN-3 on M-R"),
    ("3.5.1", "Table 3.3", "dbn3_mnist_rbi", 71.49, "%", "DBN-3 on M-RBI"),
    ("3.5.1", "Table 3.3", "dae2_convex", 81.56, "%", "DAE-2 on CS"),
    ("3.5.1", "Table 3.3", "dae2_mnist_rot", 88.06, "%", "DAE-2 on M-R"),
    ("3.5.1", "Table 3.3", "dae2_mnist_rbi", 55.08, "%", "DAE-2 on M-RBI"),
    ("3.5.1", "Table 3.3", "cae2_convex", 80.70, "%", "CAE-2 on CS"),
    ("3.5.1", "Table 3.3", "cae2_mnist_rot", 86.38, "%", "CAE-2 on M-R"),
    ("3.5.1", "Table 3.3", "cae2_mnist_rbi", 51.75, "%", "CAE-2 on M-RBI"),
    ("3.5.1", "Table 3.3", "mdae2_convex", 81.90, "%", "mDAE-2 on CS"),
    ("3.5.1", "Table 3.3", "mdae2_mnist_rot", 89.64, "%", "mDAE-2 on M-R"),
    ("3.5.1", "Table 3.3", "mdae2_mnist_rbi", 53.88, "%", "mDAE-2 on M-RBI"),
    ("3.5.2", "Table 3.4", "chop_butterfly", 66.17, "%", "CHOP on the Butterfly dataset (+- 2.3)"),
    ("3.5.3", "Table 3.5", "chop_animals", 85.9, "%", "CHOP on the Animals dataset (+- 2.4)"),
    ("3.5.3", "Table 3.5", "nnsvm_animals", 84.30, "%", "NN-SVM on Animals (+- 1.0)"),
]


def table() -> pd.DataFrame:
    """Every published value: section, table, key, value, unit, description (Table 5.2 per class included)."""
    rows = list(VALUES)
    for cls, (avg, top) in TABLE_5_2.items():
        rows.append(("5.5", "Table 5.2", f"gm_average_{cls}", avg, "%", f"GM average grasp success, {cls}"))
        rows.append(("5.5", "Table 5.2", f"gm_top_{cls}", top, "%", f"GM top-ranked grasp success, {cls}"))
    # 5.5, the simulated evaluation: accuracies, top grasps (text after Table 5.2), recalls (Tables 5.3, 5.4)
    for m, acc in ACCURACY.items():
        rows.append(("5.5", "text", f"{m}_accuracy", 100 * acc, "%", f"{m.upper()} success-prediction accuracy"))
    for m, (k, n, printed) in TOP_GRASP.items():
        rows.append(("5.5", "text", f"{m}_top", printed, "%", f"{m.upper()} top grasp success ({k}/{n} scenes)"))
    for _, c in confusion_tables().iterrows():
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
    for m, rate in TABLE_5_5_RATES.items():
        rows.append(
            ("5.6", "Table 5.5", f"trial_{m}", 100 * rate, "%", f"{m.upper()} success, {TABLE_5_5_SCENES} scenes")
        )
    for (first, second), p in TABLE_5_5_P.items():
        (_, b), (c, _) = TABLE_5_5[(first, second)]
        rows.append(("5.6", "Table 5.5", f"p_{first}_{second}", p, "p", f"two-tailed McNemar, b = {b}, c = {c}"))
    return pd.DataFrame(rows, columns=["section", "table", "key", "value", "unit", "description"])


def value(key: str) -> float:
    """One published value by key."""
    t = table()
    hit = t.loc[t["key"] == key, "value"]
    if hit.empty:
        raise KeyError(f"no thesis value {key!r}")
    return float(hit.iloc[0])
