# The generative grasp model GM (thesis 5.2, 5.3.3, 5.5): demonstrate -> learn_generative -> generate_grasps[split,
# shard] (the candidates of sim.candidate_source, gm or random, which rollout executes: sim.smk) ->
# evaluate_generative and failure_table, plus the random baseline on the test scenes (generate_baseline ->
# rollout_baseline); demonstrate -> demo_check (the demonstrations under pose noise).
# Science: pipeline/grasping/generative/ (demonstration, demo_views, model, hand_geometry, transfer, objective,
# generation, sources, stages), pipeline/grasping/evaluation/ (generative, failures, demo_check); helpers:
# workflow/rules/dag/generative.py.
# Config: the `grasping` section (and `sim`). Docs: docs/generative.md, "Stages".

GM = f"{RESULTS}/grasping"


rule demonstrate:
    input:
        **(dag.split_object_inputs(rules, checkpoints, "train") or SIM_OBJECTS),
    output:
        demos=f"{GM}/demos.parquet",
        attempts=f"{GM}/demo_attempts.parquet",
        views=f"{GM}/demo_views.parquet",
        mcap=f"{GM}/demos.mcap",
        figure=report(
            f"{GM}/demos.png",
            category="5.2 GM per class",
            caption="../report/demos.rst",
        ),
    log:
        f"{LOGS}/demonstrate.log",
    benchmark:
        f"{BENCH}/demonstrate.tsv"
    priority: CRITICAL_PATH
    conda:
        ENV
    threads: cfg("grasping.demonstrate.threads")
    resources:
        mem_mb=dag.mem_mb(605),
        runtime=30,
    params:
        sim=dag.grasping_sim_params(config, "demonstrate"),
        grasping=dag.grasping_params(config, "demonstrate"),
        objects=dag.split_objects_param(rules, checkpoints, "train"),
    message:
        "grasping: scripted demonstrations of the 10 grasp types and their 7 views (5.2.5, Figure 5.3)"
    script:
        "../scripts/demonstrate.py"


# The demonstrations checked as a user would: each re-executed on its own object under small pose noise
# (pipeline/grasping/evaluation/demo_check.py; docs/demonstration.md, "Checked under pose noise").
rule demo_check:
    input:
        **(dag.split_object_inputs(rules, checkpoints, "train") or SIM_OBJECTS),
        demos=rules.demonstrate.output.demos,
    output:
        table=f"{GM}/demo_check/demo_check.parquet",
        trials=f"{GM}/demo_check/trials.parquet",
        markdown=f"{GM}/demo_check/demo_check.md",
    log:
        f"{LOGS}/demo_check.log",
    benchmark:
        f"{BENCH}/demo_check.tsv"
    conda:
        ENV
    threads: cfg("grasping.demo_check.threads")
    resources:
        mem_mb=1000,
        runtime=10,
    params:
        sim=dag.grasping_sim_params(config, "demo_check"),
        grasping=dag.grasping_params(config, "demo_check"),
        objects=dag.split_objects_param(rules, checkpoints, "train"),
    message:
        "grasping: the 10 demonstrations re-executed under pose noise (5.2.5)"
    script:
        "../scripts/demo_check.py"


rule learn_generative:
    input:
        demos=rules.demonstrate.output.demos,
        views=rules.demonstrate.output.views,
    output:
        models=directory(f"{GM}/gm/models"),
        summary=f"{GM}/gm/summary.parquet",
        markdown=f"{GM}/gm/summary.md",
    log:
        f"{LOGS}/learn_generative.log",
    benchmark:
        f"{BENCH}/learn_generative.tsv"
    priority: CRITICAL_PATH
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=dag.mem_mb(513),
        runtime=20,
    params:
        gm=dag.gm_params(config, "learn_generative"),
    message:
        "grasping: contact and configuration models of every (grasp, view) pair (5.2.1-5.2.2, 5.2.5)"
    script:
        "../scripts/learn_generative.py"


# A shard's candidate grasps from sim.candidate_source: GM on the scene's reference view (the models above), or
# random around it.
rule generate_grasps:
    input:
        unpack(lambda wc: dag.candidate_inputs(config, rules)),  # + the GM models for the gm source
    output:
        table=SIM_CANDIDATES,
    log:
        f"{LOGS}/generate_grasps/{{split}}_{{shard}}.log",
    benchmark:
        f"{BENCH}/generate_grasps/{{split}}_{{shard}}.tsv"
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=dag.sim_runtime(config, "generate_grasps"),
    params:
        sim=dag.candidate_sim_params(config),
        source=cfg("sim.candidate_source"),
        gm=dag.candidate_params(config),
    message:
        "grasping: {params.source} candidate grasps of {wildcards.split} shard {wildcards.shard}"
    script:
        "../scripts/generate_grasps.py"


# The random baseline on the same test scenes: its own candidates and rollouts under results/grasping/baseline/.
use rule generate_grasps as generate_baseline with:
    input:
        scenes=rules.sample_scenes.output.table,
        views=rules.render_views.output.table,
    output:
        table=f"{GM}/baseline/candidates/{{split}}/{{shard}}.parquet",
    log:
        f"{LOGS}/generate_baseline/{{split}}_{{shard}}.log",
    benchmark:
        f"{BENCH}/generate_baseline/{{split}}_{{shard}}.tsv"  # not generate_grasps' file: same {split}/{shard}
    wildcard_constraints:
        split="test",
    params:
        sim=dag.sim_params(config, "generate_grasps"),
        source="random",
        gm={},


use rule rollout as rollout_baseline with:
    input:
        **SIM_OBJECTS,
        scenes=rules.sample_scenes.output.table,
        candidates=rules.generate_baseline.output.table,
    output:
        table=f"{GM}/baseline/rollouts/{{split}}/{{shard}}.parquet",
        mcap=f"{GM}/baseline/rollouts/{{split}}/{{shard}}.mcap",
    log:
        f"{LOGS}/rollout_baseline/{{split}}_{{shard}}.log",
    benchmark:
        f"{BENCH}/rollout_baseline/{{split}}_{{shard}}.tsv"
    wildcard_constraints:
        split="test",


rule evaluate_generative:
    input:
        unpack(lambda wc: dag.evaluate_generative_inputs(config, rules)),
    output:
        table=f"{GM}/evaluation/generative.parquet",
        markdown=report(
            f"{GM}/evaluation/generative.md",
            category="5.2 GM per class",
            caption="../report/generative.rst",
        ),
        figure=report(
            f"{GM}/evaluation/generative.png",
            category="5.2 GM per class",
            caption="../report/generative.rst",
        ),
    log:
        f"{LOGS}/evaluate_generative.log",
    benchmark:
        f"{BENCH}/evaluate_generative.tsv"
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        source=cfg("sim.candidate_source"),
    message:
        "grasping: Table 5.2 counterpart, GM against the random source on the test scenes (5.5)"
    script:
        "../scripts/evaluate_generative.py"


# Where the grasps fail, per class and type, GM beside random on the same test scenes
# (pipeline/grasping/evaluation/failures.py; docs/generative.md, "Where the grasps fail").
rule failure_table:
    input:
        unpack(lambda wc: dag.failure_inputs(config, rules)),
    output:
        table=f"{GM}/failures/failures.parquet",
        markdown=report(
            f"{GM}/failures/failures.md",
            category="5.2 GM per class",
            caption="../report/failures.rst",
        ),
        figure=report(
            f"{GM}/failures/failures.png",
            category="5.2 GM per class",
            caption="../report/failures.rst",
        ),
    log:
        f"{LOGS}/failure_table.log",
    benchmark:
        f"{BENCH}/failure_table.tsv"
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        success_fraction=cfg("sim.executor.success_fraction"),
        lift_height=cfg("sim.executor.lift_height"),
    message:
        "grasping: the failure split per class and grasp type, GM and random on the test scenes (5.3.3, 5.5)"
    script:
        "../scripts/failure_table.py"


TARGETS["generative"] = dag.generative_targets(config, rules)
