"""mine_layer[dataset, layer]: one step of Algorithm 1 (Sections 3.3.2-3.3.6, pipeline.chop.layers.learn_layer)
on R^layer, read from layer1.parquet or the previous step's outputs; a checkpoint, see chop.smk."""

import numpy as np

from pipeline.chop import grouping, layers, vocabulary
from pipeline.core.formats import read_json, read_parquet, write_json
from pipeline.core.stage import Stage

smk = snakemake  # noqa: F821 (injected by Snakemake)
dataset, layer = smk.wildcards.dataset, int(smk.wildcards.layer)
stage = Stage(smk, "mine_layer", dataset)  # one seed per dataset: every layer derives from it
p = layers.Params.from_dict({**smk.params.chop, "seed": stage.seed})

if layer == 1:
    l1 = read_parquet(smk.input.layer1)
    r = layers.layer1_realisations(l1[l1.split == "train"])
    proj = grouping.layer1_projections(p.theta)
    if len(r) == 0:
        stage.log.warning("%s: no layer-1 features in any training image (blank images?)", dataset)
else:
    n1 = read_json(smk.input.status)["n_layer1"]
    r = layers.realisations_from_table(read_parquet(smk.input.realisations), p.max_size, n1)
    proj = vocabulary.projections_from_frame(read_parquet(smk.input.projections))

res = layers.learn_layer(r, layer, p, proj, np.random.default_rng([p.seed, layer]), stage.log)
status = dict(res.status, dataset=dataset)
if status["continue"] and layer + 1 >= p.max_layers:
    status.update({"continue": False, "reason": f"chop.max_layers = {p.max_layers} reached"})
nxt = res.next if res.next is not None else layers.next_layer(r, None, [], [], p, layer)
for name, (data, schema) in vocabulary.layer_tables(res, nxt, layer).items():
    stage.write_parquet(data, smk.output[name], schema)
write_json(status, smk.output.status, default=float)
stage.log.info("status: %s", status.get("reason"))
