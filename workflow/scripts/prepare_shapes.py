"""prepare_shapes[dataset]: one shape dataset as an images table plus a contact sheet."""

from pipeline.core.formats import save_figure
from pipeline.core.stage import Stage
from pipeline.shapes import datasets as shapes
from pipeline.shapes.custom import custom

smk = snakemake  # noqa: F821 (injected by Snakemake)
name = smk.wildcards.dataset
stage = Stage(smk, "prepare_shapes", name)
p = smk.params

if p.custom is not None:
    data = custom(p.custom["folder"], p.custom["csv"], p.size, log=stage.log)
else:
    shapes.verify_checksums(p.resources, shapes.DATASET_FILES[name])
    data = shapes.build(name, p.resources, p.sizes["train"], p.sizes["test"], stage.rng(), p.size)

counts = data.table.groupby(["split", "class_name"]).size()
stage.log.info("%s: %d images, %s", name, len(data.table), data.table.groupby("split").size().to_dict())
stage.log.info("per class:\n%s", counts.to_string())
if len(data.table) == 0:
    raise shapes.DataError(f"dataset {name!r} came out empty; check shapes.sizes.{name}")

stage.write_parquet(shapes.to_table(data), smk.output.table, classes=sorted(set(data.table["class_name"])))
save_figure(shapes.contact_sheet(data, p.sheet_n, name), smk.output.sheet)
