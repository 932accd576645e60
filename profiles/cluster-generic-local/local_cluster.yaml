# What scripts/local_cluster.py gives every job besides its declared inputs, and what it lets a job write undeclared.
# share: checkpoint outputs (globs under the working directory). Snakemake evaluates a checkpoint-dependent input
#   function again inside each job and treats the checkpoint as done only when all its outputs exist, so these
#   travel with every job, as they would on a storage-plugin cluster.
share:
  - "results/chop/*/layers/*/*"        # mine_layer (a checkpoint per layer)
  - "results/objects/objects.parquet"  # make_objects
  - "results/objects/rejected.parquet"
  - "results/objects/meshes.parquet"
# allow: RULE=GLOB, files RULE may write without declaring them: none (every rule declares what it writes).
allow: []
