"""Table 3.3 (Section 3.5.1) in the thesis's layout: its five published rows and this run's methods beneath them.

Columns CS, M-R, M-RBI (datasets `convex`, `mnist_rot`, `mnist_rbi`); rows DBN-3 [112], DAE-2, CAE-2, mDAE-2 [27]
and CHOP as printed (`pipeline.reporting.thesis_values`), then each method of the classification summary (CHOP and
the baselines, the same splits), the mean accuracy over its repeats, and a last row with each column's split
sizes, since the thesis's numbers are at 8,000 / 50,000 (CS) and 12,000 / 50,000 (M-R, M-RBI) and the default
profile's are not (`profiles/mnist_rot_thesis.yaml` runs those sizes).
"""

from __future__ import annotations

import pandas as pd

from pipeline.reporting import thesis_values as TV

#: dataset -> Table 3.3's column
COLUMNS = {"convex": "CS", "mnist_rot": "M-R", "mnist_rbi": "M-RBI"}
#: thesis value key prefix -> Table 3.3's row, in the printed order
PUBLISHED = {"dbn3": "DBN-3 [112]", "dae2": "DAE-2 [27]", "cae2": "CAE-2 [27]", "mdae2": "mDAE-2 [27]",
             "chop": "CHOP (thesis, with [158])"}  # fmt: skip
#: classification method -> its row
MEASURED = {"chop": "CHOP, pyramid descriptor", "hog_svm": "HOG + linear SVM", "cnn": "small CNN (early stopping)",
            "pixels_knn": "raw-pixel kNN"}  # fmt: skip


def table_3_3(summary: pd.DataFrame) -> pd.DataFrame:
    """One row per published algorithm (`source` "thesis") and per measured method (`source` "this run"), accuracy %
    as text per column ("-" where not run), and a `split` row of train / test sizes.

    `summary` is the classification summary (`pipeline.experiments.classification.SUMMARY_SCHEMA`: dataset, method,
    accuracy_mean, repeats, n_train, n_test), any datasets; only Table 3.3's three are used."""
    cols = list(COLUMNS.values())
    rows = [
        {"algorithm": label, **{COLUMNS[d]: f"{TV.value(f'{key}_{d}'):.2f}" for d in COLUMNS}, "source": "thesis"}
        for key, label in PUBLISHED.items()
    ]
    s = summary[summary["dataset"].isin(list(COLUMNS))]
    methods = [m for m in MEASURED if m in set(s["method"])] + sorted(set(s["method"]) - set(MEASURED))
    for m in methods:
        acc = s[s["method"] == m].set_index("dataset")["accuracy_mean"]
        cells = {COLUMNS[d]: f"{100 * acc[d]:.2f}" if d in acc else "-" for d in COLUMNS}
        rows.append({"algorithm": MEASURED.get(m, m), **cells, "source": "this run"})
    sizes = s.drop_duplicates("dataset").set_index("dataset")
    split = {COLUMNS[d]: f"{sizes.n_train[d]} / {sizes.n_test[d]}" if d in sizes.index else "-" for d in COLUMNS}
    rows.append({"algorithm": "split (train / test images)", **split, "source": "this run"})
    return pd.DataFrame(rows, columns=["algorithm", *cols, "source"])
