"""stage_profile: where the run's time went, per stage, from every job's benchmark file (pipeline.reporting.profile)."""

from pipeline.core.formats import save_figure
from pipeline.core.stage import Stage
from pipeline.core.tables import write_markdown
from pipeline.reporting import profile as pr

smk = snakemake  # noqa: F821 (injected by Snakemake)
stage = Stage(smk, "stage_profile")
table, jobs = pr.profile(smk.params.bench)
for row in jobs[jobs["error"].ne("")].itertuples():
    stage.log.warning("malformed benchmark file %s: %s (left out of the sums)", row.path, row.error)
stage.write_parquet(table, smk.output.table, pr.SCHEMA)
write_markdown(pr.markdown(table, jobs), smk.output.markdown)
save_figure(pr.figure(table), smk.output.figure)
stage.log.info("%d benchmark files, %d stages, %.0f s wall in all", len(jobs), len(table), table["wall_s"].sum())
