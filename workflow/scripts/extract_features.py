"""extract_features[dataset]: layer-1 realisations of every image (thesis Section 3.3.1) and one row per image
(pipeline.chop.vocabulary.layer1_tables)."""

from dataclasses import asdict

from pipeline.chop import vocabulary
from pipeline.chop.layers import Params
from pipeline.core.stage import Stage
from pipeline.shapes.datasets import load_images

smk = snakemake  # noqa: F821 (injected by Snakemake)
stage = Stage(smk, "extract_features", smk.wildcards.dataset)
p = Params.from_dict(smk.params.chop)
meta, images = load_images(smk.input.images)

feats, index = vocabulary.layer1_tables(meta, images, p)
stage.log.info(
    "%d features over %d images (%.1f per image); %d images without edges are carried empty",
    len(feats),
    len(index),
    len(feats) / max(len(index), 1),
    int((index.n_features == 0).sum()),
)
stage.write_parquet(feats, smk.output.table, vocabulary.LAYER1_SCHEMA, chop_params=asdict(p))
stage.write_parquet(index, smk.output.images, vocabulary.IMAGES_SCHEMA)
