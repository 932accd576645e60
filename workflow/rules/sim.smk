# Part II simulation: scenes, simulated depth views, rollouts (thesis 5.3.3, 5.4).
# sample_scenes -> render_views -> [generate_grasps, generative.smk] -> rollout, each per (split, shard); seeds from
# pipeline.core.seeds.derive_seed(seed, stage, split, shard). Science: pipeline/sim/ (hand, scene_sampling, scenes,
# camera, depth_noise, colourise, candidates, rollout); stage bodies: pipeline/sim/stages.py; helpers:
# workflow/rules/dag/sim.py. Config: the `sim` section. Docs: docs/simulation.md.

SIM = f"{RESULTS}/grasping"
SIM_SHARD = "{split}/{shard}"
# A shard's candidate grasps (the format of pipeline/sim/candidates.py), which rollout executes: a candidate source
# of the grasping floor writes them (generate_grasps, generative.smk, included after this file).
SIM_CANDIDATES = f"{SIM}/candidates/{SIM_SHARD}.parquet"
# the catalogue (ancient) and the model.xml and convex/ of every object of the job's split, which the simulation
# reads by the catalogue's paths; SIM_OBJECTS_DIGEST (a param) reruns a stage when its split's objects change
SIM_OBJECTS = dag.split_object_inputs(rules, checkpoints)
SIM_OBJECTS_DIGEST = dag.split_objects_param(rules, checkpoints)


if not SIM_OBJECTS:

    # The objects stage (objects.smk) is not in this workflow: a few primitives stand in so the DAG runs.
    rule sim_primitive_objects:
        output:
            catalog=f"{SIM}/primitives/objects.parquet",
        log:
            f"{LOGS}/sim_primitive_objects.log",
        benchmark:
            f"{BENCH}/sim_primitive_objects.tsv"
        conda:
            ENV
        threads: 1
        resources:
            mem_mb=500,
            runtime=2,
        params:
            folder=f"{SIM}/primitives",
        message:
            "sim: primitive stand-in objects (the objects stage is not included)"
        script:
            "../scripts/sim_primitive_objects.py"

    SIM_OBJECTS = {"catalog": rules.sim_primitive_objects.output.catalog}


rule sample_scenes:
    input:
        **SIM_OBJECTS,
    output:
        table=f"{SIM}/scenes/{SIM_SHARD}.parquet",
    log:
        f"{LOGS}/sample_scenes/{{split}}_{{shard}}.log",
    benchmark:
        f"{BENCH}/sample_scenes/{{split}}_{{shard}}.tsv"
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=1000,
        runtime=dag.sim_runtime(config, "sample_scenes"),
    params:
        sim=dag.sim_params(config, "sample_scenes"),
        objects=SIM_OBJECTS_DIGEST,
    message:
        "sim: sampling scenes of {wildcards.split} shard {wildcards.shard} (5.3.3, 5.4)"
    script:
        "../scripts/sample_scenes.py"


rule render_views:
    input:
        **SIM_OBJECTS,
        scenes=rules.sample_scenes.output.table,
    output:
        table=f"{SIM}/views/{SIM_SHARD}.parquet",
        colourised=f"{SIM}/views/{SIM_SHARD}_colourised.png",
        cameras=f"{SIM}/views/{SIM_SHARD}_cameras.png",
    log:
        f"{LOGS}/render_views/{{split}}_{{shard}}.log",
    benchmark:
        f"{BENCH}/render_views/{{split}}_{{shard}}.tsv"
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=dag.mem_mb(737),
        runtime=dag.sim_runtime(config, "render_views"),
    params:
        sim=dag.sim_params(config, "render_views"),
        objects=SIM_OBJECTS_DIGEST,
    message:
        "sim: rendering depth views of {wildcards.split} shard {wildcards.shard} (5.3, Figures 5.4, 5.8, 5.9)"
    script:
        "../scripts/render_views.py"


rule rollout:
    input:
        **SIM_OBJECTS,
        scenes=rules.sample_scenes.output.table,
        candidates=SIM_CANDIDATES,
    output:
        table=f"{SIM}/rollouts/{SIM_SHARD}.parquet",
        mcap=f"{SIM}/rollouts/{SIM_SHARD}.mcap",
    log:
        f"{LOGS}/rollout/{{split}}_{{shard}}.log",
    benchmark:
        f"{BENCH}/rollout/{{split}}_{{shard}}.tsv"
    conda:
        ENV
    threads: cfg("sim.threads")
    resources:
        mem_mb=dag.mem_mb(481, 2),
        runtime=dag.sim_runtime(config, "rollout"),
    params:
        sim=dag.sim_params(config, "rollout"),
        objects=SIM_OBJECTS_DIGEST,
    message:
        "sim: executing the candidate grasps of {wildcards.split} shard {wildcards.shard} (5.3.3)"
    script:
        "../scripts/rollout.py"


TARGETS["sim"] = dag.sim_targets(config, rules)
