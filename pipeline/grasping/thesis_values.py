"""The thesis's published numbers that the grasping stages are compared with, with where they are printed.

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
