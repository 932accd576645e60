"""paired_trial[shard]: scenes, robot-camera reference views, GM candidates, each method's top feasible grasp
executed once (thesis 5.6; pipeline.grasping.trial.run_shard)."""

from pipeline.core.io import Stage
from pipeline.grasping import gm_stages
from pipeline.grasping import trial as TR
from pipeline.sim import stages as ST

smk = snakemake  # noqa: F821
stage = Stage(smk, "paired_trial", smk.wildcards.shard)
trial, sim = smk.params.trial, smk.params.sim
methods = {m: TR.RANKERS[m] for m in smk.params.methods if m in TR.RANKERS}
methods |= TR.network_rankers({m: smk.input[m] for m in smk.params.methods if m in TR.NETWORKS}, stage.log)
out = TR.run_shard(
    ST.load_catalog(smk.input.catalog),
    sim,
    trial,
    int(smk.wildcards.shard),
    stage.rng,
    models=gm_stages.load_models(smk.input.gm_models),
    gm=smk.params.gm,
    methods={m: methods[m] for m in smk.params.methods},
    mcap_path=smk.output.mcap,
    backend=ST.resolve_backend(trial["backend"]),
    threads=stage.threads,
    seed=stage.seed,
    metadata={"seed": str(stage.seed)},
    log=stage.log,
)
stage.write_parquet(out["outcomes"], smk.output.outcomes, TR.OUTCOME_SCHEMA)
stage.write_parquet(out["scenes"], smk.output.scenes)
stage.write_parquet(out["views"], smk.output.views, ST.VIEW_SCHEMA)
stage.write_parquet(out["candidates"], smk.output.candidates)
