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
chop_eval:
  infer_datasets: [animals, mnist_rot]
  retrieve_datasets: [animals]
  classify_datasets: [animals, mnist_rot]
  classify: {repeats: 2, cnn: {epochs: 2}}
  growth: {units: [1, 2], images_per_class: 3, test_images: 5}
  or_ablation: {train_images: 40, test_images: 40}
  inspect: {images: 2}
