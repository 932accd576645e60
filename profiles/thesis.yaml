# Thesis profile: the thesis's own numbers, for a cluster or a GPU box (DESIGN.md section 3).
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
  infer_datasets: [animals, mnist_rot, mnist_rbi, convex]
  retrieve_datasets: [animals, mnist]
  classify_datasets: [animals, mnist_rot, mnist_rbi, convex]
  classify: {repeats: 10}      # Tables 3.4-3.5: 10 trials
  growth: {units: [1, 2, 3, 4, 5, 10, 15, 20, 25, 30], test_images: 200}
  or_ablation: {train_images: 20000, test_images: 2000}
