"""inspect_realisations[dataset]: test images with their top-layer realisations projected onto layer 1."""

from pipeline.chop import features
from pipeline.core.formats import read_parquet, save_figure
from pipeline.core.stage import Stage
from pipeline.experiments.inspection import figure, project_to_layer1
from pipeline.shapes.datasets import load_images

smk = snakemake  # noqa: F821 (injected by Snakemake)
dataset = smk.wildcards.dataset
stage = Stage(smk, "inspect_realisations", dataset)
meta, images = load_images(smk.input.images)
real = read_parquet(smk.input.table)
theta = int((read_parquet(smk.input.parts).layer == 1).sum())  # layer-1 parts = filter pairs
test = meta.index[meta.split == "test"][: smk.params.n]
imgs, supports, titles = [], [], []
for i in test:
    mine = real[real.image == meta.id[i]]
    top = int(mine.layer.max()) if len(mine) else 1
    roots = mine.rid[mine.layer == top].to_numpy()
    supports.append(project_to_layer1(mine, top, roots))
    imgs.append(images[i])
    titles.append(f"image {meta.id[i]} ({meta.class_name[i]}): {len(roots)} layer-{top} realisations")
    stage.log.info(titles[-1])
save_figure(figure(imgs, supports, titles, features.gabor_filters(theta)), smk.output.figure)
