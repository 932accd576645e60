# The thesis as a Snakemake DAG (docs/architecture.md). Rules are plumbing; the science is in pipeline/.
#   snakemake --cores 2 all                                   # default profile (config.yaml)
#   snakemake --cores 2 all --configfile profiles/smoke.yaml  # minutes, used by the tests
# Each rule file adds what `all` builds to TARGETS[<family>]; report.smk, included last, collects them.
import os

from snakemake.utils import min_version

min_version("9.0")


configfile: os.path.join(workflow.basedir, "config.yaml")


include: "workflow/rules/common.smk"
include: "workflow/rules/shapes.smk"
include: "workflow/rules/chop.smk"
include: "workflow/rules/chop_eval.smk"
include: "workflow/rules/objects.smk"
include: "workflow/rules/sim.smk"
include: "workflow/rules/generative.smk"
include: "workflow/rules/evaluative.smk"
include: "workflow/rules/trial.smk"
include: "workflow/rules/report.smk"


rule all:
    default_target: True
    input:
        targets=lambda wc: [f for files in TARGETS.values() for f in files],
        report=rules.report.output.html,
