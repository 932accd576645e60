# What scripts/local_cluster.py gives every job besides its declared inputs, and what it lets a job write undeclared.
# share: checkpoint outputs (globs under the working directory). Snakemake evaluates a checkpoint-dependent input
#   function again inside each job and treats the checkpoint as done only when all its outputs exist, so these
#   travel with every job, as they would on a storage-plugin cluster.
share:
  - "results/chop/*/layers/*/*"        # mine_layer (a checkpoint per layer)
  - "results/objects/objects.parquet"  # make_objects
  - "results/objects/rejected.parquet"
# allow: RULE=GLOB, files RULE writes without declaring them. make_objects writes each object's mesh.obj and
#   object.json beside the catalogue (read by decompose_mesh[object_id]); a checkpoint cannot declare per-object
#   files, and on a cluster without a shared filesystem they would be lost (docs/scale.md, "Known gaps").
allow:
  - "make_objects=results/objects/*/mesh.obj"
  - "make_objects=results/objects/*/object.json"
