"""sim_primitive_objects: a few primitive stand-in objects, used only when the objects stage is not included."""

from pipeline.core.stage import Stage
from pipeline.sim import catalog as CAT

smk = snakemake  # noqa: F821 (injected by Snakemake)
stage = Stage(smk, "sim_primitive_objects")
catalog = CAT.write_primitive_objects(smk.params.folder)
stage.log.info("%d primitive objects under %s", len(catalog), smk.params.folder)
stage.write_parquet(catalog, smk.output.catalog)
