# make_objects (checkpoint): the procedural 20-class set (Section 5.4) plus external meshes: the catalogue and one
# declared bundle of every object's OBJ text (decompose_mesh[object_id] writes each object's mesh.obj from it).
from pathlib import Path

from pipeline.core.stage import Stage
from pipeline.objects.objectset import CATALOG_SCHEMA, MESHES_SCHEMA, REJECTED_SCHEMA, make_objects, mesh_bundle

stage = Stage(snakemake, "make_objects")
p = snakemake.params
folder = Path(snakemake.output.table).parent.as_posix()  # results/objects: the catalogue's mesh_path / model_path
objects = make_objects(p.counts, p.test_fraction, int(stage.config["seed"]), max_extent=p.max_extent,
                       results=folder, external=p.external, log=stage.log)  # fmt: skip
cat = objects.catalog
stage.log.info("%d objects (%d train over %d classes, %d test over %d classes), %d external rejected",
               len(cat), (cat.split == "train").sum(), cat[cat.split == "train"].class_name.nunique(),
               (cat.split == "test").sum(), cat[cat.split == "test"].class_name.nunique(), len(objects.rejected))  # fmt: skip
stage.write_parquet(objects.rejected, snakemake.output.rejected, REJECTED_SCHEMA)
stage.write_parquet(mesh_bundle(objects), snakemake.output.meshes, MESHES_SCHEMA)
stage.write_parquet(cat, snakemake.output.table, CATALOG_SCHEMA)
