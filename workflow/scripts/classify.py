"""classify[dataset]: the CHOP pyramid descriptor (pipeline.experiments.descriptor; frames, grid and layer weights
by cross-validation) vs raw-pixel kNN, HOG + linear SVM and a small CNN, same seeded splits (Sections 3.5.1-3.5.3,
Tables 3.3-3.5; Chapter 6's comparison)."""

from pipeline.core.formats import read_parquet
from pipeline.core.stage import Stage
from pipeline.core.tables import to_markdown, write_markdown
from pipeline.experiments import classification as cl
from pipeline.experiments import descriptor
from pipeline.shapes.datasets import load_images

smk = snakemake  # noqa: F821 (injected by Snakemake)
dataset = smk.wildcards.dataset
stage = Stage(smk, "classify", dataset)
p = smk.params.classify
meta, images = load_images(smk.input.images)
real, parts = read_parquet(smk.input.table), read_parquet(smk.input.parts)

ids = meta.id.to_numpy()
parts_per_layer = parts.groupby("layer").size().to_dict()
pyr = p["pyramid"]
train_ids = ids[meta.split.to_numpy() == "train"]  # the parts' mean shapes: training images only
blocks, frames, grids = descriptor.config_blocks(real, ids, train_ids, parts_per_layer, images.shape[1:], pyr)
stage.log.info(
    "CHOP pyramid blocks: %d (frames %s, grids %s, parts per layer %s)",
    len(blocks.blocks),
    frames,
    grids,
    parts_per_layer,
)

data = cl.Inputs(images, meta.label.to_numpy(), meta.split.to_numpy(), chop_blocks=blocks)
# one torch thread whatever --cores says: the CNN's floats, hence its accuracy, must not depend on the scheduler
results = cl.compare(dataset, data, p, stage.seed, 1, stage.log.info)
summary = cl.summarise(results)
stage.write_parquet(results, smk.output.table, cl.RESULTS_SCHEMA, classifier=p["classifier"])
stage.write_parquet(summary, smk.output.summary, cl.SUMMARY_SCHEMA)
write_markdown(
    to_markdown(cl.table_view(summary), f"{dataset}: accuracy % (mean ± std over {p['repeats']} splits)"),
    smk.output.view,
)
