"""generate_grasps[split, shard]: candidate grasps per scene (the `random` source until the GM exists, 5.2)."""

from pipeline.core.io import Stage, read_parquet
from pipeline.grasping import candidates, sources

smk = snakemake  # noqa: F821 (injected by Snakemake)
split, shard = smk.wildcards.split, int(smk.wildcards.shard)
stage = Stage(smk, "generate_grasps", split, shard)
scenes = read_parquet(smk.input.scenes)
views = read_parquet(smk.input.views)
table = sources.generate_candidates(scenes, views, smk.params.sim, stage.rng(), smk.params.source)
stage.log.info("%d candidates (%s) over %d scenes", len(table), table.grasp_type.value_counts().to_dict(), len(scenes))
stage.write_parquet(table, smk.output.table, candidates.CANDIDATE_SCHEMA, source=smk.params.source)
