# The thesis as a Snakemake DAG (DESIGN.md). Rules are plumbing; the science is in pipeline/.
#   snakemake --cores 2 all                                   # default profile (config.yaml)
#   snakemake --cores 2 all --configfile profiles/smoke.yaml  # minutes, used by the tests
import os

from snakemake.utils import min_version

min_version("9.0")


configfile: os.path.join(workflow.basedir, "config.yaml")


include: "workflow/rules/common.smk"
include: "workflow/rules/shapes.smk"


rule all:
    default_target: True
    input:
        shapes=expand(rules.prepare_shapes.output.table, dataset=DATASETS),
        sheets=expand(rules.prepare_shapes.output.sheet, dataset=DATASETS),
