"""retrieve[dataset]: shape retrieval with Eq. 3.6 eigenvalue descriptors (Section 3.4.5, Tables 3.1-3.2)."""

import pandas as pd

from pipeline.core.io import Stage, read_parquet
from pipeline.core.tables import to_markdown, write_markdown
from pipeline.experiments import retrieval
from pipeline.shapes.datasets import load_images

smk = snakemake  # noqa: F821 (injected by Snakemake)
dataset = smk.wildcards.dataset
stage = Stage(smk, "retrieve", dataset)
desc_p, p = smk.params.descriptor, smk.params.retrieve
meta, _ = load_images(smk.input.images)
real, edges = read_parquet(smk.input.table), read_parquet(smk.input.edges)

test = meta[meta.split == "test"]
if p["max_queries"] and p["max_queries"] < len(test):  # a seeded stratified sample of the test split
    frac = p["max_queries"] / len(test)
    test = test.groupby("label", group_keys=False).sample(frac=frac, random_state=stage.seed % 2**32)
layers = sorted(real.layer.unique())
chosen = desc_p["layers"] or layers
k = desc_p["eigenvalues"]
tables = []
for name, ls in [(str(l), [l]) for l in layers] + [("+".join(map(str, chosen)), chosen)]:
    d = retrieval.image_descriptors(real, edges, test.id.to_numpy(), ls, k)
    tables.append(
        retrieval.retrieval_table(
            dataset, name, retrieval.distances(d), test.label.to_numpy(), p["top_k"], p["bullseye_k"]
        )
    )
    stage.log.info("layers %s: top-k %s, bullseye %.2f", name, tables[-1].correct.tolist(), tables[-1].bullseye.iloc[0])
table = pd.concat(tables, ignore_index=True)
stage.write_parquet(table, smk.output.table, retrieval.RETRIEVAL_SCHEMA)
t31, t32 = retrieval.table_views(table)
write_markdown(
    [
        to_markdown(t31, f"{dataset}: Top-k retrieval counts (Table 3.1 layout)"),
        to_markdown(t32, f"{dataset}: bullseye score, % (Table 3.2 layout)", 2),
    ],
    smk.output.view,
)
