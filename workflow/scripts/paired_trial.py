"""paired_trial[shard]: scenes, robot-camera reference views, GM candidates, each method's top feasible grasp
executed once (thesis 5.6; pipeline.grasping.evaluation.trial.run_shard)."""

from pipeline.core.stage import Stage
from pipeline.grasping.evaluation import trial as TRIAL
from pipeline.grasping.evaluation import trial_methods as TM
from pipeline.grasping.generative import stages as gm_stages
from pipeline.sim import catalog as CAT
from pipeline.sim import stages as SS
from pipeline.sim import views as SV

smk = snakemake  # noqa: F821
stage = Stage(smk, "paired_trial", smk.wildcards.shard)
trial, sim = smk.params.trial, smk.params.sim
methods = {m: TM.RANKERS[m] for m in smk.params.methods if m in TM.RANKERS}
methods |= TM.network_rankers({m: smk.input[m] for m in smk.params.methods if m in TM.NETWORKS}, stage.log)
out = TRIAL.run_shard(
    CAT.load_catalog(smk.input.catalog),
    sim,
    trial,
    int(smk.wildcards.shard),
    stage.rng,
    models=gm_stages.load_models(smk.input.gm_models),
    gm=smk.params.gm,
    methods={m: methods[m] for m in smk.params.methods},
    mcap_path=smk.output.mcap,
    backend=SS.resolve_backend(trial["backend"]),
    threads=stage.threads,
    seed=stage.seed,
    metadata={"seed": str(stage.seed)},
    log=stage.log,
)
stage.write_parquet(out["outcomes"], smk.output.outcomes, TRIAL.TRIAL_OUTCOME_SCHEMA)
stage.write_parquet(out["scenes"], smk.output.scenes)
stage.write_parquet(out["views"], smk.output.views, SV.VIEW_SCHEMA)
stage.write_parquet(out["candidates"], smk.output.candidates)
