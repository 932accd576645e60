# Smoke profile: every stage on a handful of items, the whole DAG in a few minutes on 2 cores.
# Used by the tests: snakemake --cores 2 all --configfile profiles/smoke.yaml
profile: smoke
shapes:
  sizes:
    animals: {train: 60, test: 40}
    mnist: {train: 60, test: 40}
    mnist_rot: {train: 60, test: 40}
    mnist_rbi: {train: 60, test: 40}
    convex: {train: 60, test: 40}
  contact_sheet: 36
chop:
  max_layers: 3               # layers 1-3 only: a few jobs per dataset
chop_eval:
  infer_datasets: [animals, mnist_rot]
  retrieve_datasets: [animals]
  classify_datasets: [animals, mnist_rot]
  classify: {repeats: 2, cnn: {epochs: 2}}
  growth: {units: [1, 2], images_per_class: 3, test_images: 5}
  or_ablation: {train_images: 40, test_images: 40}
  inspect: {images: 2}
  hybrid: {seeds: [0], epochs: 2}   # the 6.3 hybrid: one seed, two epochs
sim:
  shards: {train: 1, test: 1}
  scenes_per_shard: 1
  views_per_scene: 3
  candidates_per_scene: 4
  training_candidates_per_scene: 8
  mcap: {grasps_per_shard: 2}
grasping:                             # a tiny GM and a short demonstrator search: seconds per stage
  demonstrate: {max_tries: 16, objects_per_type: 2, views: 3, robust_trials: 0}  # score only: the re-placement trials cost minutes
  demo_check: {trials: 2}             # the stage runs; 20 trials per demonstration are the default profile's
  gm: {n_seeds: 2000, query_kernels: 200, anneal_steps: [3, 10], config_kernels: 200}
objects:                              # a handful of objects, coarse CoACD: well under a minute
  counts: {bottle: 2, bowl: 0, can: 1, box: 1, cup: 0, mug: 1, pan: 0, shaker: 0, plate: 0, fork: 1, spoon: 0,
           spatula: 0, knife: 0, teapot: 1, teacup: 0, ball: 0, dustpan: 0, scissors: 0, funnel: 0, jug: 0}
  coacd: {threshold: 0.3, mcts_iterations: 20, mcts_max_depth: 2, mcts_nodes: 8, resolution: 500}
  silhouettes: {n_azimuth: 8, elevations: [30], large_size: 48}
  gallery_decompositions: 4
evaluative:                           # the smallest networks that run: seconds per stage
  width: 0.0625
  image_size: 32
  epochs: 1
  batch_size: 16
  pretrain: {epochs: 1, max_views: 16}
  seeds: [0]                          # one network per model: the seeds' plumbing is tested on the DAG


trial:                                # the paired trial (5.6): two scenes, a few candidates (docs/trial.md)
  shards: 1
  scenes_per_shard: 2
  candidates_per_scene: 8
