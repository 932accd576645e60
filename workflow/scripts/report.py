"""report: the thesis-structured HTML page of the whole run (results/report/index.html) and its summary (.md)."""

from pipeline.core.stage import Stage
from pipeline.reporting.report import build_report

smk = snakemake  # noqa: F821 (injected by Snakemake)
stage = Stage(smk, "report")
out = build_report(
    smk.params.results, smk.output.html, smk.params.title, skip=("report",), summary_md=smk.output.summary
)
stage.log.info("wrote %s and %s (%d inputs)", out, smk.output.summary, len(smk.input.targets))
