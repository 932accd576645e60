"""sample_scenes[split, shard]: randomised scenes, each settled once (thesis 5.3.3 steps 1-2 and 4, 5.4, Table 5.1)."""

from pipeline.core.stage import Stage
from pipeline.sim import catalog as CAT
from pipeline.sim import scenes as S
from pipeline.sim import stages as SS

smk = snakemake  # noqa: F821 (injected by Snakemake)
split, shard = smk.wildcards.split, int(smk.wildcards.shard)
stage = Stage(smk, "sample_scenes", split, shard)
catalog = CAT.load_catalog(smk.input.catalog)
table = SS.sample_scenes(catalog, smk.params.sim, split, shard, stage.rng(), stage.seed)
table = SS.settle_scenes(table, smk.params.sim, log=stage.log)
stage.log.info(
    "%d scenes over %d objects; classes %s",
    len(table),
    table.object_id.nunique(),
    table.class_name.value_counts().to_dict(),
)
stage.write_parquet(table, smk.output.table, S.SCENE_SCHEMA)
