"""The Part I experiments on learned CHOP vocabularies (thesis Sections 3.4-3.5, Chapter 6's comparison).

- `growth`: vocabulary size, MDL and inference time as classes, objects and views grow (Sections 3.4.1-3.4.3)
- `or_ablation`: classification from the top-level nodes with and without OR nodes (Section 3.4.4)
- `retrieval`: spectral shape descriptors (Eq. 3.6), Top-k and bullseye retrieval (Section 3.4.5, Tables 3.1-3.2)
- `descriptor`: the Section 3.5 classification descriptor: a spatial pyramid of part histograms in invariant frames
  (3.5.1), per-part shape distances after [158]
- `classification`: CHOP features against pixel kNN, HOG + SVM and a small CNN (Section 3.5, Tables 3.3-3.5)
- `cnn`: that small CNN, trained from scratch on CPU with early stopping (Chapter 6's deep-network side)
- `inspection`: top-layer realisations projected back onto layer 1, as pictures
"""
