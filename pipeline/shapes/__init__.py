"""The shape datasets of Part I (thesis Sections 3.4-3.5): animals, MNIST, MNIST-Rotation, MNIST-RBI, Convex
Shapes and user folders, as images tables.

- `datasets`: building, checking, reading and combining the datasets; contact sheets
"""
