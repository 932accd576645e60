"""generate_grasps[split, shard]: candidate grasps per scene from `sim.candidate_source`: `gm`, the generative
model of 5.2 on the scene's reference view (the models of learn_generative), or `random` (the baseline)."""

from pipeline.core.formats import read_parquet
from pipeline.core.stage import Stage
from pipeline.grasping.generative import sources
from pipeline.grasping.generative import stages as gm_stages

smk = snakemake  # noqa: F821 (injected by Snakemake)
split, shard = smk.wildcards.split, int(smk.wildcards.shard)
stage = Stage(smk, "generate_grasps", split, shard)
source = smk.params.source
scenes = read_parquet(smk.input.scenes)
views = read_parquet(smk.input.views)
context = {}
if source == "gm":
    context = {"models": gm_stages.load_models(smk.input.models), "gm": smk.params.gm, "log": stage.log}
    stage.log.info("%d GM models from %s", len(context["models"]), smk.input.models)
table = sources.generate_candidates(scenes, views, smk.params.sim, stage.rng(), source, split=split, **context)
stage.log.info("%d candidates (%s) over %d scenes", len(table), table.grasp_type.value_counts().to_dict(), len(scenes))
blind = table.attrs.get(sources.BLIND_KEY, [])  # reference view saw no object: counted, in the metadata
stage.log.info("%d of %d scenes without a reference cloud: %s", len(blind), len(scenes), blind[:10])
stage.write_parquet(table, smk.output.table, sources.SCHEMAS[source], source=source, **{sources.BLIND_KEY: blind})
