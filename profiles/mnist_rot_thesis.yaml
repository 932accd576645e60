# Thesis-scale M-R protocol (Section 3.5.1, Table 3.3) on a 2-core machine: 12,000 training and 50,000 test images
# of mnist_rot (mnist_rbi and convex at 12,000 / 8,000 and 50,000 when asked for), CHOP learning, inference of all
# 62,000 images, classification and the baselines on one split that uses all of each (the thesis's protocol).
# An overlay on config.yaml; run it in its own working directory so it does not replace the default results:
#   snakemake -s /path/to/Snakefile -d /elsewhere --cores 2 --configfile profiles/mnist_rot_thesis.yaml \
#     results/chop/mnist_rot/classification.md
profile: mnist_rot_thesis
shapes:
  datasets: [mnist_rot, mnist_rbi, convex]
  sizes:
    mnist_rot: {train: 12000, test: 50000}
    mnist_rbi: {train: 12000, test: 50000}
    convex: {train: 8000, test: 50000}
chop:
  datasets: [mnist_rot, mnist_rbi, convex]
chop_eval:
  infer_datasets: [mnist_rot, mnist_rbi, convex]
  retrieve_datasets: [mnist_rot]
  classify_datasets: [mnist_rot, mnist_rbi, convex]
  retrieve: {max_queries: 2000}    # a 50,000 x 50,000 distance matrix would not fit in memory
  # cross-validation of every method's settings on 3,000 of the 12,000 training images; the final fit uses all
  classify: {repeats: 1, train_fraction: 1.0, test_fraction: 1.0, cv_max_train: 3000}
  growth: {experiments: []}
