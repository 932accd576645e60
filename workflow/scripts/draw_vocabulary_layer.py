"""draw_vocabulary_layer[dataset, layer]: one layer's parts with the Gabor visualisation filters (Figure 3.1)."""

from pipeline.chop import vocabulary
from pipeline.chop.vocabulary import load_vocabulary
from pipeline.core.formats import save_figure
from pipeline.core.stage import Stage

smk = snakemake  # noqa: F821 (injected by Snakemake)
dataset, layer = smk.wildcards.dataset, int(smk.wildcards.layer)
stage = Stage(smk, "draw_vocabulary_layer", dataset, layer)
vocab = load_vocabulary(smk.input.parts.rsplit("/", 1)[0])
p = vocab.params
proj = vocabulary.all_projections(vocab.parts, vocab.modes, p.theta, p.c0, p.downsampling)
fig = vocabulary.draw_layer(proj.get(layer, []), p.theta, layer, dataset)
save_figure(fig, smk.output.figure)
stage.log.info("layer %d: %d parts drawn", layer, len(proj.get(layer, [])))
