"""or_ablation: top-1 / top-5 classification from the class of the top-level nodes, OR grouping off vs on
(Section 3.4.4; object silhouettes when used, animals until then). The experiment: pipeline.experiments.or_ablation."""

from pipeline.chop.layers import Params
from pipeline.core.stage import Stage
from pipeline.core.tables import to_markdown, write_markdown
from pipeline.experiments import or_ablation
from pipeline.shapes.datasets import load_images

smk = snakemake  # noqa: F821 (injected by Snakemake)
stage = Stage(smk, "or_ablation")
a = smk.params.ablation
source = "objects" if smk.params.use_objects else "animals"
meta, images = load_images(smk.input[source])
picks = or_ablation.pick_images(meta, a["train_images"], a["test_images"], stage.rng())
base = Params.from_dict({**smk.params.chop, "seed": stage.seed % 2**31})
df = or_ablation.run(meta, images, picks, base, a["top"], source, stage.log.info)
stage.write_parquet(df, smk.output.table)
write_markdown(to_markdown(df, or_ablation.title(source)), smk.output.view)
