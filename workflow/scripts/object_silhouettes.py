# object_silhouettes: the `objects` shape dataset (Part I): binary silhouettes of every object from many views.
from pipeline.core.formats import save_figure
from pipeline.core.stage import Stage
from pipeline.objects.objectset import bundle_meshes, load_catalog
from pipeline.objects.silhouettes import silhouette_dataset, silhouette_views
from pipeline.shapes.datasets import contact_sheet, to_table

# Its own stage name; silhouettes draw no random numbers, so the name changes only the provenance seed in the metadata.
stage = Stage(snakemake, "object_silhouettes")
s = snakemake.params.silhouettes
catalog = load_catalog(snakemake.input.catalog)
meshes = bundle_meshes(snakemake.input.meshes, catalog["object_id"].tolist())
views = silhouette_views(s["n_azimuth"], s["elevations"])
stage.log.info("%d objects x %d views at %d and %d px", len(catalog), len(views), s["size"], s["large_size"])
small, large = silhouette_dataset(catalog, meshes, views, [s["size"], s["large_size"]])
classes = sorted(set(catalog.class_name))
stage.write_parquet(to_table(small), snakemake.output.table, classes=classes, views=len(views))
stage.write_parquet(to_table(large), snakemake.output.large, classes=classes, views=len(views))
save_figure(contact_sheet(small, snakemake.params.sheet_n, "objects"), snakemake.output.sheet)
