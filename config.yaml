# Default profile: the whole thesis, scaled to finish on a 2-core laptop (DESIGN.md section 3).
# Overlays: profiles/smoke.yaml (tests, minutes) and profiles/thesis.yaml (full scale):
#   snakemake --cores 2 all --configfile profiles/smoke.yaml
# Every key is documented, with its default, in workflow/schemas/config.schema.yaml.
seed: 20190101
profile: default

shapes:
  datasets: [animals, mnist, mnist_rot, mnist_rbi, convex]
  image_size: 28
  sizes:
    animals: {train: 500, test: 500}      # 3.5.3: 50 per class for training, the rest for testing
    mnist: {train: 1000, test: 1000}
    mnist_rot: {train: 1200, test: 2000}  # 3.5.1 uses 12,000 / 50,000 (thesis profile)
    mnist_rbi: {train: 1200, test: 2000}
    convex: {train: 800, test: 2000}      # 3.5.1 uses 8,000 / 50,000

chop: {}

chop_eval:                     # issue 4: Algorithm 2, retrieval (3.4.5), classification (3.5), growth (3.4.1-3.4.3)
  infer_datasets: [animals, mnist_rot, mnist_rbi, convex]
  retrieve_datasets: [animals]
  classify_datasets: [animals, mnist_rot, mnist_rbi, convex]
  classify: {repeats: 5}       # the thesis used 10 (profiles/thesis.yaml)
  growth: {units: [1, 2, 3, 5, 8, 10]}

objects: {}

sim: {}
