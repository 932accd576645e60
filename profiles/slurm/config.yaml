# Snakemake profile for a SLURM cluster (needs `pip install snakemake-executor-plugin-slurm`):
#   snakemake --profile profiles/slurm all --configfile profiles/thesis.yaml
# Per-rule threads, mem_mb and runtime come from the rules themselves; these are the fallbacks.
executor: slurm
jobs: 200
latency-wait: 60
retries: 1
rerun-incomplete: true
keep-going: true
printshellcmds: true
default-resources:
  mem_mb: 4000
  runtime: 60
  slurm_partition: "compute"
# A rule that needs other resources gets an entry of its own, e.g. a GPU rule:
# set-resources:
#   <rule>:
#     slurm_partition: "gpu"
#     slurm_extra: "'--gres=gpu:1'"
