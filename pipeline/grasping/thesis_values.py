"""The thesis's published numbers that the grasping stages are compared with, with where they are printed.

The one place for Part II's published numbers (pipeline/core/thesis_values.py joins them with Part I's for the report).

TABLE_5_2: Section 5.5, Table 5.2, "The average and top grasp performances of the Generative Model (GM) on
simulated, unbalanced data": per class (average grasp success %, top-ranked grasp success %), table collisions
ignored. Printed as "average - top"; Teapot reads 26.9 - 23.9 % (top below average), copied as printed.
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
