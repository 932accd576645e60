# gallery_decompositions: convex parts of some objects, one colour per part (Figure 5.10 style).
from pathlib import Path

from pipeline.core.formats import read_parquet, save_figure
from pipeline.core.stage import Stage
from pipeline.objects.gallery import gallery
from pipeline.objects.meshes import load_mesh
from pipeline.objects.objectset import load_catalog

stage = Stage(snakemake, "gallery_decompositions")
catalog = load_catalog(snakemake.input.catalog)
table = read_parquet(snakemake.input.table).merge(catalog[["object_id", "model_path", "class_index"]])
# one object per class (its most divided one), the n most divided of those, in class order
best = table.sort_values(["n_parts", "object_id"], ascending=[False, True]).groupby("class_name", sort=False).head(1)
pick = best.head(snakemake.params.n).sort_values(["class_index", "object_id"])
items = [(f"{r.object_id}: {r.n_parts} parts",
          [load_mesh(p) for p in sorted((Path(r.model_path).parent / "convex").glob("part_*.obj"))])
         for r in pick.itertuples()]  # fmt: skip
save_figure(gallery(items, "Approximate convex decomposition (CoACD)"), snakemake.output.png)
