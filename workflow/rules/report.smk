# The report (docs/architecture.md section 2.3): one HTML page that follows the thesis (summary, sections 3.4-5.6,
# each table beside the thesis's published numbers) with every artifact in an appendix; its summary as Markdown.
# `snakemake --report report.html` builds Snakemake's own report from the report() annotations of the rule files.
# Include this file last: it collects TARGETS, which every other rule file fills.


rule report:
    input:
        targets=lambda wc: [f for files in TARGETS.values() for f in files],
    output:
        html=report(
            f"{RESULTS}/report/index.html",
            category="Report",
            caption="../report/report.rst",
        ),
        summary=f"{RESULTS}/report/summary.md",
    log:
        f"{LOGS}/report.log",
    benchmark:
        f"{BENCH}/report.tsv"
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        results=lambda wc, output: str(Path(output.html).parent.parent),
        title=lambda wc: f"Thesis pipeline: profile {cfg('profile')}, seed {cfg('seed')}",
    message:
        "report: the thesis's tables and figures beside this run's, and every artifact"
    script:
        "../scripts/report.py"
