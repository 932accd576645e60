"""growth[experiment]: vocabulary size, MDL of the top parts and inference time as classes / objects / views
grow, against the linear baseline (Sections 3.4.1-3.4.3, Figures 3.10-3.12). The experiment:
pipeline.experiments.growth (units, run, view); vocabularies learned in memory, inference timed per image."""

from pipeline.chop import inference, vocabulary
from pipeline.chop.layers import Params
from pipeline.core.formats import save_figure
from pipeline.core.stage import Stage
from pipeline.core.tables import to_markdown, write_markdown
from pipeline.experiments import growth
from pipeline.shapes.datasets import combine_shapes, load_images

smk = snakemake  # noqa: F821 (injected by Snakemake)
exp = smk.wildcards.experiment
stage = Stage(smk, "growth", exp)
g, use_objects = smk.params.growth, smk.params.use_objects
params = Params.from_dict({**smk.params.chop, "seed": stage.seed % 2**31})
animals = load_images(smk.input.animals)
meta, images = combine_shapes([animals] + ([load_images(smk.input.objects)] if use_objects else []))
source, units = growth.select_units(exp, meta, images, g, use_objects, stage.rng(), stage.log.warning)

learn = lambda train: vocabulary.learn_vocabulary(train, params)[:2]  # noqa: E731
df = growth.run(exp, source, units, learn, inference.infer_time, g["top_parts"], stage.log.info)
stage.write_parquet(df, smk.output.table, growth.GROWTH_SCHEMA, source=source)
save_figure(growth.plot(df, f"growth with the number of {exp} ({source})"), smk.output.figure)
write_markdown(to_markdown(growth.table_view(df), f"Growth with the number of {exp}: {source}", 3), smk.output.view)
