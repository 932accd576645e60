# make_objects (checkpoint): the procedural 20-class set (Section 5.4) plus external meshes; meshes and catalogue.
from pathlib import Path

from pipeline.core.io import Stage
from pipeline.objects.meshes import write_mesh, write_object_info
from pipeline.objects.objectset import CATALOG_SCHEMA, REJECTED_SCHEMA, make_objects

stage = Stage(snakemake, "make_objects")
p = snakemake.params
folder = Path(snakemake.output.table).parent.as_posix()  # results/objects: meshes beside the catalogue
objects = make_objects(p.counts, p.test_fraction, int(stage.config["seed"]), max_extent=p.max_extent,
                       results=folder, external=p.external, log=stage.log)  # fmt: skip
cat = objects.catalog
# unchanged objects keep their files (and mtimes), so only new or changed objects are decomposed again
for row in cat.to_dict("records"):
    write_mesh(objects.meshes[row["object_id"]], row["mesh_path"])
    write_object_info({k: row[k] for k in ("object_id", "class_name")}, f"{folder}/{row['object_id']}/object.json")
stage.log.info("%d objects (%d train over %d classes, %d test over %d classes), %d external rejected",
               len(cat), (cat.split == "train").sum(), cat[cat.split == "train"].class_name.nunique(),
               (cat.split == "test").sum(), cat[cat.split == "test"].class_name.nunique(), len(objects.rejected))  # fmt: skip
stage.write_parquet(objects.rejected, snakemake.output.rejected, REJECTED_SCHEMA)
stage.write_parquet(cat, snakemake.output.table, CATALOG_SCHEMA)
