# The paired trial (thesis 5.6, Table 5.5, Figure 5.14): paired_trial[shard] (fresh scenes on the held-out objects,
# the robot camera's reference view, GM candidates once, each method's top feasible grasp executed) ->
# collect_trial (paired outcomes, McNemar tests, Figure 5.14 counterpart). Science: pipeline/grasping/evaluation/
# {trial,feasibility,trial_methods,paired_outcomes,mcnemar}.py, pipeline/sim/scene_mcap.py; helpers:
# workflow/rules/dag/trial.py. Config: `trial`. Docs: docs/trial.md.

PAIRED = f"{RESULTS}/grasping/paired"


rule paired_trial:
    input:
        unpack(lambda wc: dag.trial_inputs(config, rules)),
        **dag.object_model_inputs(rules, checkpoints),
    output:
        outcomes=f"{PAIRED}/shards/{{shard}}.parquet",
        scenes=f"{PAIRED}/shards/{{shard}}_scenes.parquet",
        views=f"{PAIRED}/shards/{{shard}}_views.parquet",
        candidates=f"{PAIRED}/shards/{{shard}}_candidates.parquet",
        mcap=f"{PAIRED}/shards/{{shard}}.mcap",
    log:
        f"{LOGS}/paired_trial/{{shard}}.log",
    benchmark:
        f"{BENCH}/paired_trial/{{shard}}.tsv"
    conda:
        ENV
    threads: cfg("trial.threads")
    resources:
        mem_mb=dag.mem_mb(782),
        runtime=dag.sim_runtime(config, "paired_trial"),
    params:
        trial=dag.trial_params(config),
        sim=dag.trial_sim_params(config),
        gm=dag.gm_params(config, "paired_trial"),
        methods=lambda wc: dag.trial_methods(config, rules),
    message:
        "trial: paired trial shard {wildcards.shard}, methods {params.methods} (5.6)"
    script:
        "../scripts/paired_trial.py"


rule collect_trial:
    input:
        unpack(lambda wc: dag.trial_collect_inputs(config, rules)),
    output:
        outcomes=report(
            f"{PAIRED}/outcomes.parquet",
            category="5.6 Paired trial",
            caption="../report/trial_outcomes.rst",
        ),
        mcnemar=f"{PAIRED}/mcnemar.parquet",
        markdown=report(
            f"{PAIRED}/mcnemar.md",
            category="5.6 Paired trial",
            caption="../report/trial_mcnemar.rst",
        ),
        figure=report(
            f"{PAIRED}/disagreements.png",
            category="5.6 Paired trial",
            caption="../report/trial_figure.rst",
        ),
    log:
        f"{LOGS}/collect_trial.log",
    benchmark:
        f"{BENCH}/collect_trial.tsv"
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=5,
    params:
        figure_scenes=cfg("trial.figure_scenes"),
    message:
        "trial: paired outcomes, Table 5.5 McNemar tests and the Figure 5.14 counterpart"
    script:
        "../scripts/mcnemar.py"


TARGETS["trial"] = dag.trial_targets(config, rules)
