"""rollout[split, shard]: every candidate executed open-loop with mujoco.rollout (5.3.3); outcomes + MCAP."""

from pipeline.core.io import Stage, read_parquet
from pipeline.sim import stages as sim_stages

smk = snakemake  # noqa: F821 (injected by Snakemake)
split, shard = smk.wildcards.split, int(smk.wildcards.shard)
stage = Stage(smk, "rollout", split, shard)
scenes = read_parquet(smk.input.scenes)
cands = read_parquet(smk.input.candidates)
table = sim_stages.run_rollouts(
    scenes,
    cands,
    smk.params.sim,
    smk.output.mcap,
    log=stage.log,
    metadata={"split": split, "shard": str(shard), "seed": str(stage.seed)},
)
counts = table.outcome.value_counts().to_dict() if len(table) else {}
stage.log.info(
    "%d rollouts: %s; table collisions %d; %.3f s wall per grasp",
    len(table),
    counts,
    int(table.table_collision.sum()) if len(table) else 0,
    float(table.wall_s.mean()) if len(table) else 0.0,
)
stage.write_parquet(table, smk.output.table, sim_stages.ROLLOUT_SCHEMA, outcomes=counts)
