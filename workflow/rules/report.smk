# The report (docs/architecture.md section 2.3): one HTML page with every figure and table of the run.
# Include this file last: it collects TARGETS, which every other rule file fills.


rule report:
    input:
        targets=lambda wc: [f for files in TARGETS.values() for f in files],
    output:
        html=f"{RESULTS}/report/index.html",
    log:
        f"{LOGS}/report.log",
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
        "report: collecting every figure and table"
    script:
        "../scripts/report.py"
