# Snakemake profile for a SLURM cluster with a shared filesystem. Needs the pinned plugin:
#   .venv/bin/pip install -r requirements-cluster.txt -c constraints.txt
#   .venv/bin/snakemake --profile profiles/slurm all --configfile profiles/thesis.yaml
# Per-rule threads, mem_mb and runtime (minutes) come from the rules (workflow/rules/*.smk: mem_mb from the peak
# RSS measured in the default run's benchmarks, runtime from the thesis profile's projected job length; docs/scale.md);
# these are the fallbacks. A retried job asks for twice the memory (`attempt` in the rules' mem_mb).
executor: slurm
jobs: 500
latency-wait: 60
retries: 1
rerun-incomplete: true
keep-going: true
printshellcmds: true
max-jobs-per-second: 10
default-resources:
  mem_mb: 4000
  runtime: 60
  slurm_partition: "compute"
# The evaluative networks (Section 5.3): one GPU each on the GPU partition (pipeline picks CUDA automatically).
set-resources:
  pretrain_backbone:
    slurm_partition: "gpu"
    gres: "gpu:1"
  train:
    slurm_partition: "gpu"
    gres: "gpu:1"
  predict:
    slurm_partition: "gpu"
    gres: "gpu:1"
  train_seed:  # `use rule train as train_seed`: set-resources go by rule name, so each copy is named
    slurm_partition: "gpu"
    gres: "gpu:1"
  predict_seed:
    slurm_partition: "gpu"
    gres: "gpu:1"
