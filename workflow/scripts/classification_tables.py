"""classification_tables: every dataset's comparison in one table (Tables 3.3-3.5 layout)."""

import pandas as pd

from pipeline.core.formats import read_parquet
from pipeline.core.stage import Stage
from pipeline.core.tables import to_markdown, write_markdown
from pipeline.experiments import classification as cl
from pipeline.reporting import table_3_3 as T33

smk = snakemake  # noqa: F821 (injected by Snakemake)
stage = Stage(smk, "classification_tables")
summary = pd.concat([read_parquet(f) for f in smk.input.summaries], ignore_index=True)
stage.write_parquet(summary, smk.output.table, cl.SUMMARY_SCHEMA)
notes = [
    "chop: CHOP pyramid bag of parts per (frame, layer, cell), frames/grid/C by cross-validation (docs/chop-eval.md); "
    "pixels_knn: raw-pixel kNN (k by CV); hog_svm: OpenCV HOG (cell size, C by CV) + linear SVM; cnn: small PyTorch "
    "CNN (CPU, early stopping). Same seeded splits for every method; settings chosen inside each training split."
]
write_markdown(
    to_markdown(cl.table_view(summary), "Classification accuracy % (mean ± std)", notes=notes), smk.output.view
)
write_markdown(
    to_markdown(
        T33.table_3_3(summary),
        "Table 3.3 layout: accuracy % (the thesis's five rows, then this run's methods on the same splits)",
        notes=[
            "this run: mean over the repeats; the split row gives each column's training / test images "
            "(the thesis: CS 8000 / 50000, M-R and M-RBI 12000 / 50000; profiles/mnist_rot_thesis.yaml)"
        ],
    ),
    smk.output.table_3_3,
)
