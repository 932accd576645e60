"""infer[dataset]: Algorithm 2 (Section 3.2.2) on every image (train and test), plus per-image timing."""

import pandas as pd
import pyarrow as pa

from pipeline.chop import inference
from pipeline.chop import testing as chop_infer
from pipeline.core.io import Stage, read_parquet
from pipeline.core.tables import to_markdown, write_markdown
from pipeline.shapes.datasets import load_images

smk = snakemake  # noqa: F821 (injected by Snakemake)
dataset = smk.wildcards.dataset
stage = Stage(smk, "infer", dataset)
meta, images = load_images(smk.input.images)
layer1 = read_parquet(smk.input.layer1)
vocab = inference.load_vocabulary(str(smk.input.parts).rsplit("/", 1)[0])

real, edges = inference.infer(layer1, vocab, image_ids=meta["id"].to_numpy(), return_edges=True)
edges = pd.concat([edges, chop_infer.top_layer_edges(real, edges, vocab)], ignore_index=True)
stage.log.info("%d realisations over %d layers, %d labelled edges", len(real), real.layer.nunique(), len(edges))
stage.write_parquet(pa.Table.from_pandas(real, preserve_index=False), smk.output.table)
stage.write_parquet(pa.Table.from_pandas(edges, preserve_index=False), smk.output.edges)
# acceptance check on real data: the training images give back learning's realisations (Section 3.2.2)
check = chop_infer.agreement(real, read_parquet(smk.input.learned, ["layer", "image", "x", "y", "part", "label"]))
if not check.reproduced.all():
    stage.log.warning("inference does NOT reproduce learning's realisations:\n%s", check.to_string())

# timing: the first test images one at a time, extraction included (Section 3.4.1)
test = meta.index[meta.split == "test"][: smk.params.timing_images]
timing = chop_infer.timed(images[test], meta.id[test], meta.split[test], vocab)
stage.write_parquet(timing, smk.output.timing, chop_infer.TIMING_SCHEMA)
per_layer = chop_infer.summary(real, meta.set_index("id").split)
notes = (
    [
        f"Per-image inference ({len(timing)} test images, one at a time, 1 thread): "
        f"mean {timing.total_ms.mean():.2f} ms (extraction {timing.extract_ms.mean():.2f} ms, "
        f"layers 2+ {timing.infer_ms.mean():.2f} ms), median {timing.total_ms.median():.2f} ms."
    ]
    if len(timing)
    else []
)
write_markdown(
    [
        to_markdown(per_layer, f"Inference on {dataset}: realisations per layer", 2, notes),
        to_markdown(check, "Training images: learning's realisations found again by inference"),
    ],
    smk.output.summary,
)
stage.log.info("\n%s", "\n".join(notes))
