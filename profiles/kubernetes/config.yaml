# Snakemake profile for Kubernetes (needs `pip install snakemake-executor-plugin-kubernetes` and a storage
# plugin for the shared results, e.g. snakemake-storage-plugin-s3):
#   snakemake --profile profiles/kubernetes all --configfile profiles/thesis.yaml
executor: kubernetes
jobs: 100
default-storage-provider: s3
default-storage-prefix: "s3://thesis-pipeline/run"
retries: 1
rerun-incomplete: true
keep-going: true
default-resources:
  mem_mb: 4000
  runtime: 60
