"""generate_grasps[split, shard]: candidate grasps per scene (the `random` source until the GM exists, 5.2)."""

from pipeline.core.io import Stage, read_parquet
from pipeline.grasping import candidates
from pipeline.sim import stages as sim_stages

smk = snakemake  # noqa: F821 (injected by Snakemake)
split, shard = smk.wildcards.split, int(smk.wildcards.shard)
stage = Stage(smk, "generate_grasps", split, shard)
sim = smk.params.sim
if smk.params.source != "random":
    raise ValueError(f"sim.candidate_source {smk.params.source!r}: only 'random' exists so far")
scenes = read_parquet(smk.input.scenes)
views = read_parquet(smk.input.views)
table = sim_stages.generate_random(scenes, views, sim, stage.rng())
stage.log.info("%d candidates (%s) over %d scenes", len(table), table.grasp_type.value_counts().to_dict(), len(scenes))
stage.write_parquet(table, smk.output.table, candidates.CANDIDATE_SCHEMA, source=smk.params.source)
