"""report: the HTML page of the whole run (results/report/index.html)."""

from pipeline.core.io import Stage
from pipeline.core.report import build_report

smk = snakemake  # noqa: F821 (injected by Snakemake)
stage = Stage(smk, "report")
out = build_report(smk.params.results, smk.output.html, smk.params.title, skip=("report",))
stage.log.info("wrote %s (%d inputs)", out, len(smk.input.targets))
