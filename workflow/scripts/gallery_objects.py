# gallery_objects: one training object of every class, shaded (Figure 5.7 style), and every imported mesh as the user
# gave it beside the object it became, with its recorded repair.
from pipeline.core.formats import save_figure
from pipeline.core.stage import Stage
from pipeline.objects.external import original_meshes
from pipeline.objects.gallery import gallery, import_gallery
from pipeline.objects.objectset import bundle_meshes, load_catalog

stage = Stage(snakemake, "gallery_objects")
catalog = load_catalog(snakemake.input.catalog)
first = catalog.sort_values(["class_index", "split", "object_id"], ascending=[True, False, True])
first = first.groupby("class_name", sort=False).head(1)
meshes = bundle_meshes(snakemake.input.meshes, first["object_id"].tolist())
items = [(f"{r.class_name} ({r.variant})", meshes[r.object_id]) for r in first.itertuples()]
save_figure(gallery(items, f"Object set: {len(catalog)} objects, {catalog.class_name.nunique()} classes"),
            snakemake.output.png)  # fmt: skip

external = catalog[catalog.source == "external"]
ext_cfg = snakemake.params.external
originals = (original_meshes(ext_cfg["folder"] or ".", ext_cfg["csv"], external["object_id"].tolist(),
                             snakemake.params.max_extent) if ext_cfg.get("csv") and len(external) else {})  # fmt: skip
repaired = bundle_meshes(snakemake.input.meshes, external["object_id"].tolist())
pairs = [(r.object_id, originals[r.object_id], repaired[r.object_id], r.repair) for r in external.itertuples()
         if r.object_id in originals]  # fmt: skip
save_figure(import_gallery(pairs, f"Imported meshes: {len(pairs)} (as given, and as imported)"),
            snakemake.output.imported)  # fmt: skip
