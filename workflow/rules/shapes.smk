# Part I inputs: shape datasets (DESIGN.md section 2, Part I step 1).
# Built-in kinds read vendored real data (checked against resources/SHA256SUMS at run time);
# custom datasets are a folder of images and a CSV; `objects` comes from the object set (objects.smk).


def shape_inputs(wildcards):
    """The real files a dataset reads: a changed file reruns the stage."""
    from pipeline.shapes import DATASET_FILES

    name = wildcards.dataset
    if name in DATASET_FILES:
        return [f"{RESOURCES}/{rel}" for rel in DATASET_FILES[name]]
    custom = config["shapes"]["custom"].get(name)
    if custom is None:
        raise WorkflowError(
            f"shape dataset {name!r} is neither built in ({', '.join(BUILTIN_DATASETS)}, objects) "
            "nor defined under shapes.custom"
        )
    return [custom["csv"]]


rule prepare_shapes:
    message:
        "shapes: preparing the {wildcards.dataset} dataset"
    input:
        data=shape_inputs,
        sums=f"{RESOURCES}/SHA256SUMS",
    output:
        table=f"{RESULTS}/shapes/{{dataset}}/images.parquet",
        sheet=f"{RESULTS}/shapes/{{dataset}}/contact_sheet.png",
    wildcard_constraints:
        dataset="(?!objects$)[a-z][a-z0-9_]*",
    params:
        resources=RESOURCES,
        size=lambda wc: config["shapes"]["custom"].get(wc.dataset, {}).get("size", cfg("shapes.image_size")),
        sizes=lambda wc: config["shapes"]["sizes"].get(wc.dataset),
        custom=lambda wc: config["shapes"]["custom"].get(wc.dataset),
        sheet_n=cfg("shapes.contact_sheet"),
    log:
        f"{LOGS}/shapes/{{dataset}}.log",
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    script:
        "../scripts/prepare_shapes.py"
