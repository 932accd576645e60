"""report: the HTML page of the whole run (results/report/index.html)."""

from pipeline.io import Stage
from pipeline.report import build_report

smk = snakemake  # noqa: F821 (injected by Snakemake)
stage = Stage(smk, "report")
out = build_report(smk.params.results, smk.output.html, smk.params.title, skip=("report",))
stage.log.info("wrote %s (%d inputs)", out, len(smk.input.targets))
