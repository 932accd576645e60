"""extract_features[dataset]: layer-1 realisations of every image (thesis Section 3.3.1)."""

from dataclasses import asdict

import numpy as np
import pandas as pd

from pipeline.chop import features, vocabulary
from pipeline.chop.layers import Params
from pipeline.core.io import Stage
from pipeline.shapes.datasets import load_images

smk = snakemake  # noqa: F821 (injected by Snakemake)
stage = Stage(smk, "extract_features", smk.wildcards.dataset)
p = Params.from_dict(smk.params.chop)
meta, images = load_images(smk.input.images)

feats = features.extract(
    images,
    meta["id"].to_numpy(),
    theta=p.theta,
    filter_size=p.filter_size,
    filter_sigma=p.filter_sigma,
    nms_radius=p.nms_radius,
    threshold=p.threshold,
)
feats.insert(1, "split", feats["image"].map(meta.set_index("id")["split"]).astype(str))
counts = feats.groupby("image").size()
index = pd.DataFrame(
    {
        "image": meta["id"].to_numpy(np.int64),
        "split": meta["split"].astype(str),
        "label": meta["label"].to_numpy(np.int32),
        "height": meta["height"].to_numpy(np.int32),
        "width": meta["width"].to_numpy(np.int32),
        "n_features": meta["id"].map(counts).fillna(0).to_numpy(np.int32),
    }
)
empty = int((index.n_features == 0).sum())
stage.log.info(
    "%d features over %d images (%.1f per image); %d images without edges are carried empty",
    len(feats),
    len(index),
    len(feats) / max(len(index), 1),
    empty,
)
stage.write_parquet(feats, smk.output.table, vocabulary.LAYER1_SCHEMA, chop_params=asdict(p))
stage.write_parquet(index, smk.output.images, vocabulary.IMAGES_SCHEMA)
