"""classify[dataset]: CHOP features vs raw-pixel kNN, HOG + linear SVM and a small CNN, same seeded splits
(Sections 3.5.1-3.5.3, Tables 3.3-3.5; Chapter 6's comparison)."""

import numpy as np

from pipeline.core.io import Stage, read_parquet
from pipeline.core.tables import to_markdown, write_markdown
from pipeline.experiments import classification as cl
from pipeline.experiments import retrieval
from pipeline.shapes.datasets import load_images

smk = snakemake  # noqa: F821 (injected by Snakemake)
dataset = smk.wildcards.dataset
stage = Stage(smk, "classify", dataset)
p, desc_p = smk.params.classify, smk.params.descriptor
meta, images = load_images(smk.input.images)
real, edges, parts = read_parquet(smk.input.table), read_parquet(smk.input.edges), read_parquet(smk.input.parts)

ids = meta.id.to_numpy()
parts_per_layer = parts.groupby("layer").size().to_dict()
layers = desc_p["layers"] or sorted(parts_per_layer)
feats = np.concatenate(
    [
        retrieval.image_descriptors(real, edges, ids, layers, desc_p["eigenvalues"]),
        cl.bag_of_parts(real, ids, parts_per_layer, p["grid"], images.shape[1:]),
    ],
    axis=1,
)
stage.log.info("CHOP features: %d per image (layers %s, parts per layer %s)", feats.shape[1], layers, parts_per_layer)

data = cl.Inputs(images, meta.label.to_numpy(), meta.split.to_numpy(), feats)
# one torch thread whatever --cores says: the CNN's floats, hence its accuracy, must not depend on the scheduler
results = cl.compare(dataset, data, p, stage.seed, 1, stage.log.info)
summary = cl.summarise(results)
stage.write_parquet(results, smk.output.table, cl.RESULTS_SCHEMA, classifier=p["classifier"])
stage.write_parquet(summary, smk.output.summary, cl.SUMMARY_SCHEMA)
write_markdown(
    to_markdown(cl.table_view(summary), f"{dataset}: accuracy % (mean ± std over {p['repeats']} splits)"),
    smk.output.view,
)
