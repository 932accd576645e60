# The workflow profile: Snakemake reads profiles/default/ beside the Snakefile on every run of this workflow, on
# top of any --profile (the command line overrides both; `--workflow-profile none` skips it).
#
# Snakemake 9.27 runs its job selection again `timespan` after every selection pass that leaves jobs waiting, and
# every job that finishes while others wait starts one more such chain of passes. Each pass re-evaluates the
# params, resources and input sizes of every waiting job, even with no core free. At the default 1 s, 25 minutes
# into the default DAG 113 timers were alive at once and the Snakemake process used half of one of the 2 cores
# (docs/architecture.md, "The Snakemake process"; benchmarks/bench_scheduler.py). A finished job still starts the
# next one at once; only the idle re-checks wait longer, and 100 submissions per 5 s (20 a second) is more than a
# cluster needs here. Cost: Snakemake's exit waits up to 5 s for its last timer.
max-jobs-per-timespan: "100/5s"
