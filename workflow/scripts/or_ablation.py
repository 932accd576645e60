"""or_ablation: top-1 / top-5 classification from the class of the top-level nodes, OR grouping off vs on
(Section 3.4.4; object silhouettes when used, animals until then)."""

import dataclasses

import numpy as np
import pandas as pd

from pipeline.chop import inference
from pipeline.chop import layers as chop
from pipeline.chop import testing as chop_infer
from pipeline.core.io import Stage
from pipeline.core.tables import to_markdown, write_markdown
from pipeline.experiments import classification as cl
from pipeline.shapes.datasets import load_images

smk = snakemake  # noqa: F821 (injected by Snakemake)
stage = Stage(smk, "or_ablation")
a = smk.params.ablation
source = "objects" if smk.params.use_objects else "animals"
meta, images = load_images(smk.input[source])
rng = stage.rng()
labels = meta.label.to_numpy()
picks = {}
for split, n in (("train", a["train_images"]), ("test", a["test_images"])):
    idx = np.flatnonzero(meta.split == split)
    picks[split] = cl.stratified_subset(idx, labels, min(1.0, n / len(idx)), rng)
base = chop.Params.from_dict({**smk.params.chop, "seed": stage.seed % 2**31})
rows = []
for grouping in (False, True):
    params = dataclasses.replace(base, or_grouping=grouping)
    parts, vocab, _ = chop_infer.learn_vocabulary(images[picks["train"]], params)
    real = {s: inference.infer(chop_infer.extract(images[i], i, params), vocab) for s, i in picks.items()}
    scores = cl.top_node_scores(
        real["train"],
        dict(zip(picks["train"], labels[picks["train"]])),
        real["test"],
        picks["test"],
        int(labels.max()) + 1,
    )
    n_labels = parts.groupby("layer").label.nunique()
    for k in a["top"]:
        acc = cl.top_k_accuracy(scores, labels[picks["test"]], k)
        rows.append(
            dict(
                source=source,
                or_grouping=grouping,
                top_k=k,
                accuracy=acc,
                layers=int(parts.layer.max()),
                parts=len(parts),
                labels=int(n_labels.sum()),
                n_train=len(picks["train"]),
                n_test=len(picks["test"]),
            )
        )
        stage.log.info(
            "OR grouping %s: top-%d %.4f (%d parts, %d labels)", grouping, k, acc, len(parts), n_labels.sum()
        )
df = pd.DataFrame(rows)
stage.write_parquet(df, smk.output.table)
write_markdown(
    to_markdown(
        df,
        f"OR-node grouping ablation on {source} (Section 3.4.4; thesis: 24.9 -> 29.5 top-1, "
        "60.7 -> 72.1 top-5 on 20 object classes)",
    ),
    smk.output.view,
)
