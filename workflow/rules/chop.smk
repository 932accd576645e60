# Part I learning: CHOP vocabulary learning, Algorithm 1 (thesis Sections 3.1-3.3).
# extract_features -> mine_layer (a checkpoint per layer: the data decides how many) -> vocabulary -> pictures.
# Helpers: workflow/rules/dag/chop.py. Config: the `chop` section. Formats: docs/chop-format.md.

CHOP = f"{RESULTS}/chop/{{dataset}}"
CHOP_LAYER = f"{CHOP}/layers/layer{{layer}}"


rule extract_features:
    input:
        images=rules.prepare_shapes.output.table,
    output:
        table=f"{CHOP}/layer1.parquet",
        images=f"{CHOP}/layer1_images.parquet",
    log:
        f"{LOGS}/extract_features/{{dataset}}.log",
    benchmark:
        f"{BENCH}/extract_features/{{dataset}}.tsv"
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=dag.mem_mb(254, 2),
        runtime=10,
    params:
        chop=dag.chop_params(config),
    message:
        "chop: layer-1 features of {wildcards.dataset} (Section 3.3.1)"
    script:
        "../scripts/extract_features.py"


checkpoint mine_layer:
    input:
        unpack(partial(dag.mine_inputs, rules)),
    output:
        modes=f"{CHOP_LAYER}/modes.parquet",
        parts=f"{CHOP_LAYER}/parts.parquet",
        realisations=f"{CHOP_LAYER}/realisations.parquet",
        projections=f"{CHOP_LAYER}/projections.parquet",
        status=f"{CHOP_LAYER}/status.json",
    log:
        f"{LOGS}/mine_layer/{{dataset}}_layer{{layer}}.log",
    benchmark:
        f"{BENCH}/mine_layer/{{dataset}}_layer{{layer}}.tsv"
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=dag.mem_mb(537, 4),
        runtime=240,
    params:
        chop=dag.chop_params(config, "mine_layer"),
    message:
        "chop: mining layer {wildcards.layer} of {wildcards.dataset} (Sections 3.3.2-3.3.6)"
    script:
        "../scripts/mine_layer.py"


rule vocabulary:
    input:
        layer1=rules.extract_features.output.table,
        modes=partial(dag.layer_files, checkpoints, "modes"),
        parts=partial(dag.layer_files, checkpoints, "parts"),
        realisations=partial(dag.layer_files, checkpoints, "realisations"),
        status=partial(dag.layer_files, checkpoints, "status"),
    output:
        parts=f"{CHOP}/vocabulary/parts.parquet",
        modes=f"{CHOP}/vocabulary/modes.parquet",
        realisations=f"{CHOP}/vocabulary/realisations.parquet",
        or_groups=f"{CHOP}/vocabulary/or_groups.parquet",
        summary=f"{CHOP}/vocabulary/summary.md",
    log:
        f"{LOGS}/vocabulary/{{dataset}}.log",
    benchmark:
        f"{BENCH}/vocabulary/{{dataset}}.tsv"
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=4000,
        runtime=10,
    params:
        chop=dag.chop_params(config),
    message:
        "chop: the {wildcards.dataset} vocabulary as tables"
    script:
        "../scripts/vocabulary.py"


rule draw_vocabulary_layer:
    input:
        parts=rules.vocabulary.output.parts,
        modes=rules.vocabulary.output.modes,
    output:
        figure=f"{CHOP}/vocabulary/layer{{layer}}.png",
    log:
        f"{LOGS}/draw_vocabulary_layer/{{dataset}}_layer{{layer}}.log",
    benchmark:
        f"{BENCH}/draw_vocabulary_layer/{{dataset}}_layer{{layer}}.tsv"
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=5,
    message:
        "chop: drawing layer {wildcards.layer} of the {wildcards.dataset} vocabulary (Figure 3.1)"
    script:
        "../scripts/draw_vocabulary_layer.py"


rule vocabulary_pictures:
    input:
        figures=partial(dag.vocabulary_figures, checkpoints, rules),
        summary=rules.vocabulary.output.summary,
    output:
        index=f"{CHOP}/vocabulary/pictures.md",
    log:
        f"{LOGS}/vocabulary_pictures/{{dataset}}.log",
    benchmark:
        f"{BENCH}/vocabulary_pictures/{{dataset}}.tsv"
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=500,
        runtime=2,
    message:
        "chop: index of the {wildcards.dataset} vocabulary pictures"
    script:
        "../scripts/vocabulary_pictures.py"


TARGETS["chop"] = dag.chop_targets(config, rules)
