# Thesis profile: the thesis's own numbers, for a cluster or a GPU box (docs/architecture.md section 4).
#   snakemake --profile profiles/slurm all --configfile profiles/thesis.yaml
profile: thesis
shapes:
  sizes:
    animals: {train: 500, test: 9500}      # 3.5.3: 50 per class, the rest for testing, 10 repeats
    mnist: {train: 60000, test: 10000}
    mnist_rot: {train: 12000, test: 50000} # 3.5.1
    mnist_rbi: {train: 12000, test: 50000}
    convex: {train: 8000, test: 50000}
chop_eval:
  infer_datasets: [animals, mnist, mnist_rot, mnist_rbi, convex]
  retrieve_datasets: [animals, mnist]
  classify_datasets: [animals, mnist_rot, mnist_rbi, convex]
  classify: {repeats: 10}      # Tables 3.4-3.5: 10 trials
  timing_images: 500
  growth: {units: [1, 2, 3, 4, 5, 10, 15, 20, 25, 30], test_images: 200}
  or_ablation: {train_images: 20000, test_images: 2000}
sim:
  # 5.3.3: 20,025 training scenes, ~1.08 M grasps in all. 25 scenes per shard: at the thesis's GM settings a
  # generate_grasps job is 45-80 min on one core and a rollout job (2,500 rollouts) 2-4 min on 2 threads
  # (docs/scale.md: scripts/cost_thesis.py projects every stage from the default run's benchmarks).
  shards: {train: 800, test: 160}
  scenes_per_shard: 25
  views_per_scene: 20
  candidates_per_scene: 100
  training_candidates_per_scene: 100
  threads: 2                          # rollout jobs: many small jobs pack a cluster better than few wide ones
grasping:                             # the notes' generation (spec/grasp-generator-notes.md): 100k seeds, 30 + 470 steps
  gm: {n_seeds: 100000, query_kernels: 5000, anneal_steps: [30, 470], min_contact_points: 50}
objects:                              # Section 5.4: 294 objects, 250 train over 20 classes, 44 test over 19
  counts: {bottle: 25, bowl: 20, can: 20, box: 22, cup: 18, mug: 22, pan: 14, shaker: 14, plate: 16, fork: 14,
           spoon: 16, spatula: 12, knife: 14, teapot: 12, teacup: 14, ball: 10, dustpan: 1, scissors: 8, funnel: 8,
           jug: 14}
  coacd: {threshold: 0.05, mcts_iterations: 150, mcts_max_depth: 3, mcts_nodes: 20, resolution: 2000}  # CoACD defaults (pre-processing off)
  silhouettes: {large_size: 128, n_azimuth: 24, elevations: [0, 20, 40, 60]}
  gallery_decompositions: 20
evaluative:                           # 5.3, 5.5: full VGG-16 / ResNet-50 networks, 224 x 224 views, 20 epochs
  width: 1.0
  image_size: 224
  epochs: 20
  patience: 5
  pretrain: {epochs: 10, max_views: 0}
  seeds: [0]                          # the thesis trained each network once; add seeds for the spread
  train_views: 1                      # the thesis pairs each training grasp with its one view (5.3.3 step 5)
  threads: 8                          # a GPU box: CUDA is picked automatically, the threads feed the CPU side

trial:                                # the paired trial (5.6) at the size a cluster affords (docs/trial.md)
  shards: 20
  scenes_per_shard: 25                # 500 scenes: 80 % power down to an 8-point difference (the thesis: 20)
  candidates_per_scene: 1000          # 5.3.3 step 3 for the robot: top 100 of each of the 10 types
  threads: 4
