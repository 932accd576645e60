"""retrieve[dataset]: shape retrieval with Eq. 3.6 eigenvalue descriptors (Section 3.4.5, Tables 3.1-3.2) and, as a
second row on the same queries, the Section 3.5 pyramid descriptor: the queries (a seeded stratified sample of the
test split) and the tables by pipeline.experiments.retrieval."""

import pandas as pd

from pipeline.core.formats import read_parquet
from pipeline.core.stage import Stage
from pipeline.core.tables import to_markdown, write_markdown
from pipeline.experiments import retrieval
from pipeline.shapes.datasets import load_images

smk = snakemake  # noqa: F821 (injected by Snakemake)
dataset = smk.wildcards.dataset
stage = Stage(smk, "retrieve", dataset)
desc_p, p = smk.params.descriptor, smk.params.retrieve
meta, images = load_images(smk.input.images)
real, edges = read_parquet(smk.input.table), read_parquet(smk.input.edges)
parts_per_layer = read_parquet(smk.input.parts).groupby("layer").size().to_dict()

queries = retrieval.sample_queries(meta, p["max_queries"], stage.seed)
k, top_k, bullseye_k = desc_p["eigenvalues"], p["top_k"], p["bullseye_k"]
table = retrieval.run(dataset, real, edges, queries, desc_p["layers"], k, top_k, bullseye_k, stage.log.info)
pyramid = retrieval.pyramid_run(
    dataset, real, queries, parts_per_layer, images.shape[1:], p["pyramid"], top_k, bullseye_k, stage.log.info
)
table = pd.concat([table, pyramid], ignore_index=True)
stage.write_parquet(table, smk.output.table, retrieval.RETRIEVAL_SCHEMA)
t31, t32 = retrieval.table_views(table)
write_markdown(
    [
        to_markdown(t31, f"{dataset}: Top-k retrieval counts (Table 3.1 layout)"),
        to_markdown(t32, f"{dataset}: bullseye score, % (Table 3.2 layout)", 2),
    ],
    smk.output.view,
)
