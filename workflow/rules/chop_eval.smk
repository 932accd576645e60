# Part I evaluation: CHOP inference (Algorithm 2, Section 3.2.2), shape retrieval (3.4.5),
# classification against three baselines (3.5, Chapter 6), vocabulary growth (3.4.1-3.4.3), OR ablation (3.4.4)
# and an inspection picture. Reads the learning stages' artifacts (workflow/rules/chop.smk, included before).
# Helpers: workflow/rules/dag/chop_eval.py. Config: the `chop_eval` section.

CHOP_OUT = f"{RESULTS}/chop/{{dataset}}"


rule infer:
    input:
        images=rules.prepare_shapes.output.table,
        layer1=rules.extract_features.output.table,
        parts=rules.vocabulary.output.parts,
        modes=rules.vocabulary.output.modes,
        learned=rules.vocabulary.output.realisations,
    output:
        table=f"{CHOP_OUT}/inference.parquet",
        edges=f"{CHOP_OUT}/inference_edges.parquet",
        timing=f"{CHOP_OUT}/inference_timing.parquet",
        summary=f"{CHOP_OUT}/inference.md",
    log:
        f"{LOGS}/infer/{{dataset}}.log",
    benchmark:
        f"{BENCH}/infer/{{dataset}}.tsv"
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=dag.mem_mb(1512, 4),
        runtime=30,
    params:
        timing_images=cfg("chop_eval.timing_images"),
    message:
        "chop_eval: Algorithm 2 on the {wildcards.dataset} images"
    script:
        "../scripts/infer.py"


rule retrieve:
    input:
        images=rules.prepare_shapes.output.table,
        table=rules.infer.output.table,
        edges=rules.infer.output.edges,
        parts=rules.infer.input.parts,
    output:
        table=f"{CHOP_OUT}/retrieval.parquet",
        view=report(
            f"{CHOP_OUT}/retrieval.md",
            category="3.4.5 Retrieval",
            caption="../report/retrieval.rst",
        ),
    log:
        f"{LOGS}/retrieve/{{dataset}}.log",
    benchmark:
        f"{BENCH}/retrieve/{{dataset}}.tsv"
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=4000,
        runtime=10,
    params:
        descriptor=cfg("chop_eval.descriptor"),
        retrieve=cfg("chop_eval.retrieve"),
    message:
        "chop_eval: shape retrieval (Tables 3.1-3.2) on {wildcards.dataset}"
    script:
        "../scripts/retrieve.py"


rule classify:
    input:
        images=rules.prepare_shapes.output.table,
        table=rules.infer.output.table,
        parts=rules.infer.input.parts,
    output:
        table=f"{CHOP_OUT}/classification.parquet",
        summary=f"{CHOP_OUT}/classification_summary.parquet",
        view=f"{CHOP_OUT}/classification.md",
    log:
        f"{LOGS}/classify/{{dataset}}.log",
    benchmark:
        f"{BENCH}/classify/{{dataset}}.tsv"
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=dag.mem_mb(803, 2),
        runtime=240,
    params:
        classify=cfg("chop_eval.classify"),
    message:
        "chop_eval: CHOP vs pixel kNN, HOG+SVM and a CNN on {wildcards.dataset}"
    script:
        "../scripts/classify.py"


rule classification_tables:
    input:
        summaries=dag.expand(
            rules.classify.output.summary,
            dataset=dag.chop_eval_datasets(config, "classify_datasets"),
        ),
    output:
        table=f"{RESULTS}/chop/classification_summary.parquet",
        view=report(
            f"{RESULTS}/chop/classification_summary.md",
            category="3.5 Classification",
            caption="../report/classification.rst",
        ),
        table_3_3=f"{RESULTS}/chop/table_3_3.md",
    log:
        f"{LOGS}/classification_tables.log",
    benchmark:
        f"{BENCH}/classification_tables.tsv"
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    message:
        "chop_eval: the classification comparison across datasets (Tables 3.3-3.5)"
    script:
        "../scripts/classification_tables.py"


rule growth:
    input:
        unpack(lambda wc: dag.growth_inputs(config, rules)),
    output:
        table=f"{RESULTS}/chop/growth/{{experiment}}.parquet",
        figure=report(
            f"{RESULTS}/chop/growth/{{experiment}}.png",
            category="3.4 Growth and OR grouping",
            caption="../report/growth.rst",
        ),
        view=f"{RESULTS}/chop/growth/{{experiment}}.md",
    log:
        f"{LOGS}/growth/{{experiment}}.log",
    benchmark:
        f"{BENCH}/growth/{{experiment}}.tsv"
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=dag.mem_mb(365),
        runtime=60,
    params:
        growth=dag.growth_params(config),
        chop=dag.chop_params(config),
        use_objects=dag.use_objects(config),
    message:
        "chop_eval: vocabulary growth with the number of {wildcards.experiment} (Figures 3.10-3.12)"
    script:
        "../scripts/growth.py"


rule or_ablation:
    input:
        unpack(lambda wc: dag.growth_inputs(config, rules)),
    output:
        table=f"{RESULTS}/chop/or_ablation.parquet",
        view=report(
            f"{RESULTS}/chop/or_ablation.md",
            category="3.4 Growth and OR grouping",
            caption="../report/or_ablation.rst",
        ),
    log:
        f"{LOGS}/or_ablation.log",
    benchmark:
        f"{BENCH}/or_ablation.tsv"
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=dag.mem_mb(323),
        runtime=60,
    params:
        ablation=cfg("chop_eval.or_ablation"),
        chop=dag.chop_params(config, "or_ablation"),
        use_objects=dag.use_objects(config),
    message:
        "chop_eval: top-1/top-5 with and without OR grouping (Section 3.4.4)"
    script:
        "../scripts/or_ablation.py"


rule inspect_realisations:
    input:
        images=rules.prepare_shapes.output.table,
        table=rules.infer.output.table,
        parts=rules.infer.input.parts,
    output:
        figure=f"{CHOP_OUT}/inspection.png",
    log:
        f"{LOGS}/inspect/{{dataset}}.log",
    benchmark:
        f"{BENCH}/inspect_realisations/{{dataset}}.tsv"
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=5,
    params:
        n=cfg("chop_eval.inspect.images"),
    message:
        "chop_eval: top-layer realisations of {wildcards.dataset} test images, projected to layer 1"
    script:
        "../scripts/inspect_realisations.py"


# Section 6.3's hybrid: a CNN started from CHOP's layer-1 filters and layer-2 parts vs the same CNN from a random
# start (pipeline.experiments.hybrid); every configured dataset in one job (about 2 CPU-minutes at the default size).
rule hybrid:
    input:
        unpack(lambda wc: dag.hybrid_inputs(config, rules)),
    output:
        curves=f"{RESULTS}/chop/hybrid/curves.parquet",
        runs=f"{RESULTS}/chop/hybrid/runs.parquet",
        summary=f"{RESULTS}/chop/hybrid/summary.parquet",
        view=report(
            f"{RESULTS}/chop/hybrid/hybrid.md",
            category="6.3 CHOP-initialised CNN",
            caption="../report/hybrid.rst",
        ),
        figure=f"{RESULTS}/chop/hybrid/curves.png",
    log:
        f"{LOGS}/hybrid.log",
    benchmark:
        f"{BENCH}/hybrid.tsv"
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=1500,
        runtime=60,
    params:
        hybrid=cfg("chop_eval.hybrid"),
        datasets=dag.hybrid_datasets(config),
    message:
        "chop_eval: the 6.3 hybrid, CHOP-initialised vs random CNN on {params.datasets}"
    script:
        "../scripts/hybrid.py"


TARGETS["chop_eval"] = dag.chop_eval_targets(config, rules)
