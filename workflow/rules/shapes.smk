# Part I inputs: shape datasets (docs/architecture.md section 2.1, step 1).
# Built-in kinds read vendored real data (checked against resources/SHA256SUMS at run time);
# custom datasets are a folder of images and a CSV; `objects` comes from the object set (objects.smk).
# Helpers: workflow/rules/dag/shapes.py. Config: the `shapes` section.


rule prepare_shapes:
    input:
        # vendored files ship with the workflow's source: local() keeps them out of a default storage provider
        data=lambda wc: [
            local(f) for f in dag.shape_inputs(config, RESOURCES, wc.dataset)
        ],
        sums=local(f"{RESOURCES}/SHA256SUMS"),
    output:
        table=f"{RESULTS}/shapes/{{dataset}}/images.parquet",
        sheet=f"{RESULTS}/shapes/{{dataset}}/contact_sheet.png",
    log:
        f"{LOGS}/shapes/{{dataset}}.log",
    benchmark:
        f"{BENCH}/prepare_shapes/{{dataset}}.tsv"
    wildcard_constraints:
        dataset=r"(?!objects\b)[a-z][a-z0-9_]*",  # `objects` comes from object_silhouettes
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        resources=lambda wc, input: str(Path(input.sums).parent),
        size=lambda wc: config["shapes"]["custom"]
        .get(wc.dataset, {})
        .get("size", cfg("shapes.image_size")),
        sizes=lambda wc: config["shapes"]["sizes"].get(wc.dataset),
        custom=lambda wc: config["shapes"]["custom"].get(wc.dataset),
        sheet_n=cfg("shapes.contact_sheet"),
    message:
        "shapes: preparing the {wildcards.dataset} dataset"
    script:
        "../scripts/prepare_shapes.py"


TARGETS["shapes"] = dag.shapes_targets(config, rules)
