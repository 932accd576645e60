# The evaluative networks EM1 and EM2 (thesis 5.3, 5.5), and beyond the thesis EM-L (`eml`, the grasp-centred patch
# network, init scratch: no pretraining): build_dataset[split] -> pretrain_backbone[model] (init
# pretrain) -> train[model] (and train_seed[seed, model] for evaluative.seeds after the first) -> predict[model,
# split] (predict_seed) -> evaluate_simulation (Tables 5.3-5.4, Figure 5.12, top-grasp
# success of GM, GEA1, GEA2 and the random source). Science: pipeline/grasping/evaluative/ (dataset, networks,
# preprocessing, training, pretraining, model_files), pipeline/grasping/evaluation/simulated.py; helpers:
# workflow/rules/dag/evaluative.py. Config: the `evaluative` section. Docs: docs/evaluative.md.

EM = f"{RESULTS}/grasping"


rule build_dataset:
    input:
        unpack(lambda wc: dag.dataset_inputs(config, rules, wc.split)),
    output:
        grasps=f"{EM}/dataset/{{split}}.parquet",
        views=f"{EM}/dataset/{{split}}_views.parquet",
        summary=f"{EM}/dataset/{{split}}_summary.parquet",
        markdown=f"{EM}/dataset/{{split}}_summary.md",
    log:
        f"{LOGS}/build_dataset/{{split}}.log",
    benchmark:
        f"{BENCH}/build_dataset/{{split}}.tsv"
    priority: CRITICAL_PATH
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=dag.mem_mb(1277, 3),
        runtime=120,
    params:
        evaluative=dag.evaluative_params(config, "build_dataset"),
    message:
        "evaluative: the {wildcards.split} grasp dataset, grasps in their view's camera frame (5.3, 5.5)"
    script:
        "../scripts/build_dataset.py"


rule pretrain_backbone:
    input:
        grasps=dag.fmt(rules.build_dataset.output.grasps, split="train"),
        views=dag.fmt(rules.build_dataset.output.views, split="train"),
    output:
        weights=f"{EM}/models/{{model}}_backbone.pt",
        table=f"{EM}/models/{{model}}_pretrain_log.parquet",
    log:
        f"{LOGS}/pretrain_backbone/{{model}}.log",
    benchmark:
        f"{BENCH}/pretrain_backbone/{{model}}.tsv"
    wildcard_constraints:
        model="em1|em2",
    conda:
        ENV
    threads: cfg("evaluative.threads")
    resources:
        mem_mb=dag.mem_mb(795, 2),
        runtime=720,
    params:
        evaluative=dag.evaluative_params(config, "pretrain_backbone"),
        # outside the outputs, so a killed job's checkpoint survives Snakemake's cleanup and the rerun resumes
        checkpoint=lambda wc, output: f"{output.weights}.checkpoint",
    message:
        "evaluative: pretraining the {wildcards.model} backbone on the object classes of the training views"
    script:
        "../scripts/pretrain_backbone.py"


rule train:
    input:
        unpack(lambda wc: dag.train_inputs(config, rules, wc.model)),
    output:
        weights=f"{EM}/models/{{model}}.pt",
        table=f"{EM}/models/{{model}}_log.parquet",
        figure=f"{EM}/models/{{model}}_learning_curve.png",
        # the kept weights on the validation part, written here (the val grasps and the weights are in memory,
        # and the file shows what the selection saw); predict[model, split] covers the dataset splits
        val_predictions=f"{EM}/predictions/{{model}}/val.parquet",
    log:
        f"{LOGS}/train/{{model}}.log",
    benchmark:
        f"{BENCH}/train/{{model}}.tsv"
    wildcard_constraints:
        model="em1|em2|eml",
    conda:
        ENV
    threads: cfg("evaluative.threads")
    resources:
        mem_mb=dag.mem_mb(772, 2),
        runtime=720,
    params:
        evaluative=lambda wc: dag.train_params(config, wc.model),
        network_seed=lambda wc: dag.network_seed(config, wc),
        # outside the outputs: Snakemake deletes an incomplete job's outputs, not this; the rerun
        # (--rerun-incomplete) resumes from the last finished epoch, and the script removes it when done
        checkpoint=lambda wc, output: f"{output.weights}.checkpoint",
    message:
        "evaluative: training {wildcards.model} with the cross-entropy of Eq. 5.9 (5.3, 5.5)"
    script:
        "../scripts/train_evaluative.py"


# evaluative.seeds after the first: the same training with another seed (the same pretrained backbone), beside the
# main run's files, for the spread over seeds in the diagnostics and the simulated evaluation
use rule train as train_seed with:
    output:
        weights=f"{EM}/models/seeds/{{seed}}/{{model}}.pt",
        table=f"{EM}/models/seeds/{{seed}}/{{model}}_log.parquet",
        figure=f"{EM}/models/seeds/{{seed}}/{{model}}_learning_curve.png",
        val_predictions=f"{EM}/predictions/seeds/{{seed}}/{{model}}/val.parquet",
    log:
        f"{LOGS}/train/seeds/{{seed}}/{{model}}.log",
    benchmark:
        f"{BENCH}/train/seeds/{{seed}}/{{model}}.tsv"
    wildcard_constraints:
        model="em1|em2|eml",
        seed="[0-9]+",
    message:
        "evaluative: training {wildcards.model} with seed {wildcards.seed} (the spread over seeds)"


rule predict:
    input:
        weights=rules.train.output.weights,
        grasps=rules.build_dataset.output.grasps,
        views=rules.build_dataset.output.views,
    output:
        table=f"{EM}/predictions/{{model}}/{{split}}.parquet",
    log:
        f"{LOGS}/predict/{{model}}_{{split}}.log",
    benchmark:
        f"{BENCH}/predict/{{model}}_{{split}}.tsv"
    wildcard_constraints:
        model="em1|em2|eml",
        split="train|test",  # predictions/{model}/val.parquet is train's
    conda:
        ENV
    threads: cfg("evaluative.threads")
    resources:
        mem_mb=4000,
        runtime=20,
    params:
        evaluative=dag.evaluative_params(config, "predict"),
    message:
        "evaluative: {wildcards.model} success probabilities of the {wildcards.split} grasps"
    script:
        "../scripts/predict_evaluative.py"


use rule predict as predict_seed with:
    input:
        weights=rules.train_seed.output.weights,
        grasps=rules.build_dataset.output.grasps,
        views=rules.build_dataset.output.views,
    output:
        table=f"{EM}/predictions/seeds/{{seed}}/{{model}}/{{split}}.parquet",
    log:
        f"{LOGS}/predict/seeds/{{seed}}/{{model}}_{{split}}.log",
    benchmark:
        f"{BENCH}/predict/seeds/{{seed}}/{{model}}_{{split}}.tsv"
    wildcard_constraints:
        model="em1|em2|eml",
        split="test",
        seed="[0-9]+",
    message:
        "evaluative: {wildcards.model} (seed {wildcards.seed}) success probabilities of the {wildcards.split} grasps"


rule evaluate_simulation:
    input:
        unpack(lambda wc: dag.evaluate_simulation_inputs(config, rules)),
    output:
        table=f"{EM}/evaluation/simulation.parquet",
        markdown=f"{EM}/evaluation/simulation.md",
        confusion=f"{EM}/evaluation/confusion.parquet",
        top_grasp=f"{EM}/evaluation/top_grasp.parquet",
        rank_curve=f"{EM}/evaluation/rank_curve.parquet",
        per_class=f"{EM}/evaluation/per_class.parquet",
        figure=f"{EM}/evaluation/rank_curve.png",
        per_class_figure=f"{EM}/evaluation/per_class.png",
        seeds=f"{EM}/evaluation/simulation_seeds.parquet",
    log:
        f"{LOGS}/evaluate_simulation.log",
    benchmark:
        f"{BENCH}/evaluate_simulation.tsv"
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=5,
    params:
        evaluative=dag.evaluative_params(config, "evaluate_simulation"),
        seeds=dag.network_seeds(config),
    message:
        "evaluative: Tables 5.3-5.4, top-grasp success and Figure 5.12 on the test scenes (5.5)"
    script:
        "../scripts/evaluate_simulation.py"


# Why re-ranking does or does not help (5.5): per ranking (GM likelihood, EM1, EM2, grasp type alone, random) the
# mean within-scene AUC, top-1 / top-5 and the oracle ceiling on the validation and the kept test grasps; per
# network the spread over evaluative.seeds.
rule ranking_diagnostics:
    input:
        unpack(lambda wc: dag.ranking_diagnostics_inputs(config, rules)),
    output:
        table=f"{EM}/evaluation/ranking_diagnostics.parquet",
        breakdown=f"{EM}/evaluation/ranking_breakdown.parquet",
        markdown=f"{EM}/evaluation/ranking_diagnostics.md",
        figure=f"{EM}/evaluation/ranking_diagnostics.png",
        seeds=f"{EM}/evaluation/ranking_seeds.parquet",
    log:
        f"{LOGS}/ranking_diagnostics.log",
    benchmark:
        f"{BENCH}/ranking_diagnostics.tsv"
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=5,
    params:
        n_boot=2000,
        seeds=dag.network_seeds(config),
        evaluative=dag.evaluative_params(config, "evaluate_simulation"),
    message:
        "evaluative: ranking diagnostics on the validation and test scenes: within-scene AUC, top-k, oracle (5.5)"
    script:
        "../scripts/ranking_diagnostics.py"


TARGETS["evaluative"] = dag.evaluative_targets(config, rules)
