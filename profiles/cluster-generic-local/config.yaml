# Snakemake profile: the generic cluster executor (snakemake-executor-plugin-cluster-generic, pinned in
# requirements.txt) with a one-machine "cluster" without a shared filesystem: scripts/local_cluster.py runs each
# job as its own process in a fresh copy of the workflow code plus the job's declared inputs, and copies back only
# its declared outputs (docs/scale.md). From the repository root:
#   .venv/bin/snakemake --profile profiles/cluster-generic-local --configfile profiles/smoke.yaml all
# A real cluster takes the same two settings: its submit command (qsub, bsub, sbatch --parsable, ...) and a status
# command printing running / success / failed.
executor: cluster-generic
cluster-generic-submit-cmd: ".venv/bin/python scripts/local_cluster.py submit"
cluster-generic-status-cmd: ".venv/bin/python scripts/local_cluster.py status"
jobs: 2
latency-wait: 5
max-status-checks-per-second: 10
seconds-between-status-checks: 1  # a local "cluster": jobs of seconds, so poll often
rerun-incomplete: true
