# The workflow profile: Snakemake reads profiles/default/ beside the Snakefile on every run of this workflow, on
# top of any --profile (the command line overrides both; `--workflow-profile none` skips it).
#
# Snakemake 9.27 runs its job selection again `timespan` after every selection pass that leaves jobs waiting, and
# every job that finishes while others wait starts one more such chain of passes. Each pass re-evaluates the
# params, resources and input sizes of every waiting job, even with no core free. At the default 1 s, late in
# the default DAG 57 timers were alive at once and the Snakemake process used 69 % of one of the 2 cores
# (docs/architecture.md, "The Snakemake process"; benchmarks/bench_scheduler.py). A finished job still starts the
# next one at once; only the idle re-checks wait longer, and 100 submissions per 5 s never binds on a laptop
# (the cluster profiles submit at most 10 a second). Cost: Snakemake's exit waits up to 5 s for its last timer.
max-jobs-per-timespan: "100/5s"
