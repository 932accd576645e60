# The report (docs/architecture.md section 2.3): one HTML page that follows the thesis (summary, sections 3.4-5.6,
# each table beside the thesis's published numbers) with every artifact in an appendix; its summary as Markdown.
# `snakemake --report report.html` builds Snakemake's own report from the report() annotations of the rule files.
# Include this file last: it collects TARGETS, which every other rule file fills.
# stage_profile runs just before the report and the report shows it ("Where the time goes"): see the rule.


# Where the time goes (pipeline/reporting/profile.py): every job's benchmark file under BENCH, summed per stage.
# Benchmark files are written by Snakemake, not declared outputs, so the rule takes every final stage's outputs
# (what the report takes) as its inputs: that makes it run after every other job. A job not re-run in this
# invocation keeps its last run's file (the table shows each stage's file mtimes). Neither this rule nor the report
# can be in the profile they build: the report's benchmark is written after it finishes (the next profile shows it,
# from this run) and this rule has none.
rule stage_profile:
    input:
        targets=lambda wc: [f for files in TARGETS.values() for f in files],
    output:
        table=f"{RESULTS}/profile/stages.parquet",
        markdown=f"{RESULTS}/profile/stages.md",
        figure=report(
            f"{RESULTS}/profile/stages.png",
            category="Report",
            caption="../report/profile.rst",
        ),
    log:
        f"{LOGS}/stage_profile.log",
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        bench=BENCH,
    message:
        "report: where the time goes, wall and CPU seconds per stage from every job's benchmark file"
    script:
        "../scripts/stage_profile.py"


rule report:
    input:
        targets=lambda wc: [f for files in TARGETS.values() for f in files],
        profile=rules.stage_profile.output.markdown,
        profile_figure=rules.stage_profile.output.figure,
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
