# Part II objects: the 20-class object set of thesis Section 5.4 and its convex decomposition.
# make_objects (checkpoint) -> decompose_mesh[object_id] (parallel jobs) -> collect_decompositions;
# galleries (Figures 5.7, 5.10) and the `objects` silhouette dataset of Part I. Science: pipeline/objects/objectset.py,
# pipeline/objects/decompose.py; helpers: workflow/rules/dag/objects.py. Config: the `objects` section.
# Docs: docs/objects.md.

OBJ = f"{RESULTS}/objects"


checkpoint make_objects:
    input:
        external=dag.external_inputs(config),
    output:
        table=f"{OBJ}/objects.parquet",
        rejected=f"{OBJ}/rejected.parquet",
        meshes=f"{OBJ}/meshes.parquet",
    log:
        f"{LOGS}/objects/make_objects.log",
    benchmark:
        f"{BENCH}/objects/make_objects.tsv"
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=dag.mem_mb(346),
        runtime=20,
    params:
        counts=cfg("objects.counts"),
        test_fraction=cfg("objects.test_fraction"),
        max_extent=cfg("objects.max_extent"),
        external=cfg("objects.external"),
    message:
        "objects: generating the object set (5.4) and importing external meshes"
    script:
        "../scripts/make_objects.py"


# The bundle is ancient: a rerun of make_objects rewrites it, yet only an object whose mesh digest (a param read
# from the catalogue) changed is decomposed again (docs/objects.md, "Reruns").
rule decompose_mesh:
    input:
        meshes=ancient(rules.make_objects.output.meshes),
    output:
        mesh=f"{OBJ}/{{object_id}}/mesh.obj",
        convex=directory(f"{OBJ}/{{object_id}}/convex"),
        model=f"{OBJ}/{{object_id}}/model.xml",
        stats=f"{OBJ}/{{object_id}}/decomposition.json",
    log:
        f"{LOGS}/objects/decompose/{{object_id}}.log",
    benchmark:
        f"{BENCH}/objects/decompose/{{object_id}}.tsv"
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=dag.mem_mb(339),
        runtime=30,
    params:
        coacd=cfg("objects.coacd"),
        mesh_sha256=dag.catalog_value(checkpoints, "mesh_sha256"),
    message:
        "objects: convex decomposition of {wildcards.object_id} (CoACD, 5.4)"
    script:
        "../scripts/decompose_mesh.py"


rule collect_decompositions:
    input:
        catalog=rules.make_objects.output.table,
        stats=dag.per_object(checkpoints, rules.decompose_mesh.output.stats),
        models=dag.per_object(checkpoints, rules.decompose_mesh.output.model),
    output:
        table=f"{OBJ}/decomposition.parquet",
    log:
        f"{LOGS}/objects/collect_decompositions.log",
    benchmark:
        f"{BENCH}/collect_decompositions.tsv"
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    message:
        "objects: collecting part counts and decomposition times"
    script:
        "../scripts/collect_decompositions.py"


rule gallery_objects:
    input:
        catalog=rules.make_objects.output.table,
        meshes=rules.make_objects.output.meshes,
        external=dag.external_inputs(config),
    output:
        png=f"{OBJ}/gallery.png",
        imported=f"{OBJ}/gallery_imported.png",
    log:
        f"{LOGS}/objects/gallery_objects.log",
    benchmark:
        f"{BENCH}/gallery_objects.tsv"
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        external=cfg("objects.external"),
        max_extent=cfg("objects.max_extent"),
    message:
        "objects: gallery of every class (Figure 5.7) and of the imported meshes, as given and as imported"
    script:
        "../scripts/gallery_objects.py"


rule gallery_decompositions:
    input:
        catalog=rules.make_objects.output.table,
        table=rules.collect_decompositions.output.table,
    output:
        png=f"{OBJ}/decompositions.png",
    log:
        f"{LOGS}/objects/gallery_decompositions.log",
    benchmark:
        f"{BENCH}/gallery_decompositions.tsv"
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        n=cfg("objects.gallery_decompositions"),
    message:
        "objects: gallery of convex decompositions (Figure 5.10)"
    script:
        "../scripts/gallery_decompositions.py"


rule object_silhouettes:
    input:
        catalog=rules.make_objects.output.table,
        meshes=rules.make_objects.output.meshes,
    output:
        table=f"{RESULTS}/shapes/objects/images.parquet",
        large=f"{RESULTS}/shapes/objects/images_large.parquet",
        sheet=f"{RESULTS}/shapes/objects/contact_sheet.png",
    log:
        f"{LOGS}/shapes/objects.log",
    benchmark:
        f"{BENCH}/shapes/objects.tsv"
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=dag.mem_mb(307),
        runtime=20,
    params:
        silhouettes=cfg("objects.silhouettes"),
        sheet_n=cfg("shapes.contact_sheet"),
    message:
        "shapes: silhouettes of the object set from many views (the `objects` dataset, 3.4.3-3.4.4)"
    script:
        "../scripts/object_silhouettes.py"


rule objects_all:
    input:
        dag.objects_targets(config, rules),
    localrule: True
    message:
        "objects: all object-set artifacts"


TARGETS["objects"] = dag.objects_targets(config, rules)
