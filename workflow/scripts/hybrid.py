"""hybrid: Section 6.3's CNN started from CHOP's layer-1 filters and layer-2 parts vs the same CNN from a random
start, on every configured dataset (pipeline.experiments.hybrid)."""

from dataclasses import asdict
from pathlib import Path

import pandas as pd

from pipeline.chop.vocabulary import load_vocabulary
from pipeline.core.formats import save_figure
from pipeline.core.stage import Stage
from pipeline.core.tables import write_markdown
from pipeline.experiments import hybrid
from pipeline.shapes.datasets import load_images

smk = snakemake  # noqa: F821 (injected by Snakemake)
stage = Stage(smk, "hybrid")
p = smk.params.hybrid
curves, runs = [], []
for ds in smk.params.datasets:
    meta, images = load_images(smk.input[f"{ds}_images"])
    vocab = load_vocabulary(Path(smk.input[f"{ds}_parts"]).parent)  # its parameters: the layer-1 filters learned with
    c, r = hybrid.run_dataset(ds, images, meta.label.to_numpy(), meta.split.to_numpy(), vocab.parts, vocab.modes,
                              asdict(vocab.params), p, stage.seed % 2**31, stage.log.info)  # fmt: skip
    curves.append(c)
    runs.append(r)
curves, runs = pd.concat(curves, ignore_index=True), pd.concat(runs, ignore_index=True)
summary = hybrid.summarise(runs)
stage.write_parquet(curves, smk.output.curves, hybrid.CURVES_SCHEMA)
stage.write_parquet(runs, smk.output.runs, hybrid.RUNS_SCHEMA)
stage.write_parquet(summary, smk.output.summary, hybrid.SUMMARY_SCHEMA)
write_markdown(hybrid.markdown(summary, int(p["epochs"])), smk.output.view)
save_figure(hybrid.figure(curves, runs), smk.output.figure)
