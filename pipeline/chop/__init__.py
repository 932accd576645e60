"""CHOP, the compositional hierarchy of parts (thesis Chapter 3, Sections 3.1-3.3; Algorithms 1-4).

Learning (Algorithm 1) and inference (Algorithm 2) of the vocabulary Omega, one module per stage:

- `features`: layer-1 features, polarised filter pairs and non-maxima suppression (Section 3.3.1)
- `graphs`: image graphs, receptive fields and star edges (Section 3.1, Eq. 3.1)
- `mcec`: pairwise spatial statistics, minimum conditional entropy clustering, modes (Section 3.3.2, Eq. 3.2)
- `mdl`: SUBDUE description lengths, the compression value (Section 3.3.3, Eq. 3.4)
- `mining`: star candidates by beam search (Section 3.3.3, Algorithm 3)
- `selection`: greedy MDL part selection (Section 3.3.4, Algorithm 4, Eq. 3.5)
- `grouping`: OR nodes by shape context (Section 3.3.5)
- `layers`: learning parameters, one step Psi_{l,l+1} (Eq. 3.3), the next layer (Section 3.3.6), Algorithm 1
- `vocabulary`: Omega as tables and in memory, its assembly and pictures (Section 3.1, Figure 3.1)
- `inference`: Algorithm 2 (Section 3.2.2), its per-image timing and summaries
"""
