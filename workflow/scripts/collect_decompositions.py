# collect_decompositions: every object's part count and decomposition time as one table.
import pandas as pd

from pipeline.core.formats import read_json
from pipeline.core.stage import Stage
from pipeline.objects.decompose import DECOMPOSITION_SCHEMA, stats_row

stage = Stage(snakemake, "collect_decompositions")
rows = [stats_row(read_json(path)) for path in snakemake.input.stats]
table = pd.DataFrame(rows, columns=DECOMPOSITION_SCHEMA.names)
by_class = table.groupby("class_name").agg(parts=("n_parts", "mean"), seconds=("seconds", "mean"))
stage.log.info("%d objects, %d-%d parts, %.1f s in all\n%s", len(table), table.n_parts.min(), table.n_parts.max(),
               table.seconds.sum(), by_class.round(2).to_string())  # fmt: skip
stage.write_parquet(table, snakemake.output.table, DECOMPOSITION_SCHEMA)
