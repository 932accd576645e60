"""rollout[split, shard]: every candidate executed open-loop with mujoco.rollout (5.3.3); outcomes + MCAP."""

from pipeline.core.formats import read_parquet
from pipeline.core.stage import Stage
from pipeline.sim import rollout
from pipeline.sim import stages as SS

smk = snakemake  # noqa: F821 (injected by Snakemake)
split, shard = smk.wildcards.split, int(smk.wildcards.shard)
stage = Stage(smk, "rollout", split, shard)
scenes = read_parquet(smk.input.scenes)
cands = read_parquet(smk.input.candidates)
table = SS.run_rollouts(
    scenes,
    cands,
    smk.params.sim,
    smk.output.mcap,
    log=stage.log,
    metadata={"split": split, "shard": str(shard), "seed": str(stage.seed)},
)
summary = rollout.summarise(table)  # success over the counted grasps: table collisions ignored (5.5)
stage.log.info(
    "%d rollouts %s; %d with table collisions, %d with contact at waypoint 0 (not counted); success %d/%d = %.1f %% "
    "(95 %% Wilson %.1f-%.1f %%); %.3f s wall per grasp",
    summary["rollouts"],
    summary["outcomes"],
    summary["table_collisions"],
    summary["start_contacts"],
    summary["successes"],
    summary["counted"],
    100 * summary["success_rate"],
    100 * summary["wilson95"][0],
    100 * summary["wilson95"][1],
    float(table.wall_s.mean()) if len(table) else 0.0,
)
stage.write_parquet(table, smk.output.table, SS.ROLLOUT_SCHEMA, outcomes=summary["outcomes"], summary=summary)
