"""infer[dataset]: Algorithm 2 (Section 3.2.2) on every image (train and test), the top layer's labelled edges,
a check that the training images give back learning's realisations, and per-image timing (Section 3.4.1)."""

import pandas as pd
import pyarrow as pa

from pipeline.chop import inference, vocabulary
from pipeline.core.formats import read_parquet
from pipeline.core.stage import Stage
from pipeline.core.tables import to_markdown, write_markdown
from pipeline.shapes.datasets import load_images

smk = snakemake  # noqa: F821 (injected by Snakemake)
dataset = smk.wildcards.dataset
stage = Stage(smk, "infer", dataset)
meta, images = load_images(smk.input.images)
layer1 = read_parquet(smk.input.layer1)
vocab = vocabulary.load_vocabulary(str(smk.input.parts).rsplit("/", 1)[0])

real, edges = inference.infer(layer1, vocab, image_ids=meta["id"].to_numpy(), return_edges=True)
edges = pd.concat([edges, inference.top_layer_edges(real, edges, vocab)], ignore_index=True)
stage.log.info("%d realisations over %d layers, %d labelled edges", len(real), real.layer.nunique(), len(edges))
stage.write_parquet(pa.Table.from_pandas(real, preserve_index=False), smk.output.table)
stage.write_parquet(pa.Table.from_pandas(edges, preserve_index=False), smk.output.edges)
check = inference.agreement(real, read_parquet(smk.input.learned, inference.AGREEMENT_KEY))
if not check.reproduced.all():
    stage.log.warning("inference does NOT reproduce learning's realisations:\n%s", check.to_string())

test = meta.index[meta.split == "test"][: smk.params.timing_images]  # the first test images, one at a time
timing = inference.timed(images[test], meta.id[test], meta.split[test], vocab)
stage.write_parquet(timing, smk.output.timing, inference.TIMING_SCHEMA)
per_layer, notes = inference.summary(real, meta.set_index("id").split), inference.timing_notes(timing)
write_markdown(
    [
        to_markdown(per_layer, f"Inference on {dataset}: realisations per layer", 2, notes),
        to_markdown(check, "Training images: learning's realisations found again by inference"),
    ],
    smk.output.summary,
)
stage.log.info("\n%s", "\n".join(notes))
