# gallery_objects: one training object of every class, shaded (Figure 5.7 style).
from pipeline.core.formats import save_figure
from pipeline.core.stage import Stage
from pipeline.objects.gallery import gallery
from pipeline.objects.objectset import bundle_meshes, load_catalog

stage = Stage(snakemake, "gallery_objects")
catalog = load_catalog(snakemake.input.catalog)
first = catalog.sort_values(["class_index", "split", "object_id"], ascending=[True, False, True])
first = first.groupby("class_name", sort=False).head(1)
meshes = bundle_meshes(snakemake.input.meshes, first["object_id"].tolist())
items = [(f"{r.class_name} ({r.variant})", meshes[r.object_id]) for r in first.itertuples()]
save_figure(gallery(items, f"Object set: {len(catalog)} objects, {catalog.class_name.nunique()} classes"),
            snakemake.output.png)  # fmt: skip
