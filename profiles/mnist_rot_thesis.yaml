# Table 3.3 at the thesis's sizes (Section 3.5.1) on a 2-core machine: CS (convex, 8,000 / 50,000), M-R (mnist_rot,
# 12,000 / 50,000) and M-RBI (mnist_rbi, 12,000 / 50,000); CHOP learning, inference of every image, and CHOP with
# the same baselines (HOG + linear SVM, the small CNN with early stopping, pixel kNN) on one split that uses all of
# each (the thesis's protocol). results/chop/table_3_3.md sets them beside Table 3.3's five published rows.
# An overlay on config.yaml; run it in its own working directory so it does not replace the default results:
#   snakemake -s /path/to/Snakefile -d /elsewhere --cores 2 --configfile profiles/mnist_rot_thesis.yaml \
#     results/chop/table_3_3.md          (or results/chop/mnist_rot/classification.md for M-R alone)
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
  # cross-validation of every method's settings on 3,000 of the training images; the final fit uses all of them.
  # HOG's SVM by SGD (hinge loss): LinearSVC took 58 min of the M-R run (docs/chop-eval.md, "HOG's solver")
  classify: {repeats: 1, train_fraction: 1.0, test_fraction: 1.0, cv_max_train: 3000, hog_solver: sgd,
             methods: [chop, pixels_knn, hog_svm, cnn]}
  growth: {experiments: []}
  # the 6.3 hybrid at the thesis's M-R size (12,000 training images; animals is not in this profile). Target 0.85:
  # 0.6 is passed in the first epoch at this size (seed 0's CHOP start: 93.4 % test); 0.85 sits below the small
  # CNN's 88.9 % here (docs/results/2026-12-25-chop-hybrid.md)
  hybrid: {datasets: [mnist_rot], target_accuracy: 0.85}
