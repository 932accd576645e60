# Snakemake profile for Kubernetes. Needs the pinned plugins (requirements-cluster.txt). Pods share no filesystem,
# so every job's inputs and outputs go through a storage plugin: here `fs` over a persistent volume claim mounted at
# the same path in every pod (the claim's name and path are the cluster's; an object store works the same way with
# snakemake-storage-plugin-s3 and --default-storage-prefix s3://<bucket>/<run>). Jobs must then be self-contained:
# tests/workflow/test_cluster.py proves that with a no-shared-filesystem stand-in (docs/scale.md).
#   .venv/bin/snakemake --profile profiles/kubernetes all --configfile profiles/thesis.yaml
executor: kubernetes
default-storage-provider: fs
default-storage-prefix: /mnt/thesis-pipeline
kubernetes-persistent-volumes: ["thesis-pipeline:/mnt/thesis-pipeline"]
jobs: 200
retries: 1
rerun-incomplete: true
keep-going: true
default-resources:
  mem_mb: 4000
  runtime: 60
# The evaluative networks (Section 5.3): one NVIDIA GPU each (the plugin requests nvidia.com/gpu and tolerates it).
set-resources:
  pretrain_backbone:
    gpu: 1
    gpu_manufacturer: "nvidia"
  train:
    gpu: 1
    gpu_manufacturer: "nvidia"
  predict:
    gpu: 1
    gpu_manufacturer: "nvidia"
  train_seed:  # `use rule train as train_seed`: set-resources go by rule name, so each copy is named
    gpu: 1
    gpu_manufacturer: "nvidia"
  predict_seed:
    gpu: 1
    gpu_manufacturer: "nvidia"
