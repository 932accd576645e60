"""Benchmark: the fast Eq. 3.4 approximation (`mdl.value`) against SUBDUE's exact compression (`mdl.exact_value`).

On the layer-1 graph of the first `--images` training images of a dataset (its learned layer-1 modes), beam
search (Algorithm 3) proposes candidates; for each of the best `--candidates`, instances are counted two ways
(the upper bound mining uses, and SUBDUE's greedy non-overlapping rule) and Eq. 3.4 is computed two ways (fast
aggregate with the bound; exact compression with the disjoint instances). Prints the relative error of the value,
the ratio of instance counts, the Spearman correlation of the two rankings, and how many candidates compress
(value < 1) under each.

    .venv/bin/python benchmarks/bench_chop_mdl.py [--dataset animals] [--images 60] [--candidates 200]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dataset", default="animals")
    ap.add_argument("--images", type=int, default=60)
    ap.add_argument("--candidates", type=int, default=200)
    ap.add_argument("--results", default=str(ROOT / "results"))
    args = ap.parse_args()

    from scipy.stats import spearmanr

    from pipeline.chop import layers, mdl, mining
    from pipeline.core.formats import read_parquet

    d = Path(args.results) / "chop" / args.dataset
    l1 = read_parquet(d / "layer1.parquet")
    l1 = l1[l1.image.isin(np.sort(l1.image.unique())[: args.images])]
    modes = read_parquet(d / "vocabulary" / "modes.parquet")
    modes = modes[modes.layer == 1]
    r = layers.layer1_realisations(l1)
    params = layers.Params()
    src, dst, e = layers.label_graph(r, modes, params.rad)
    g = mining.build_index(r.label, r.x, r.y, src, dst, e, params.c0)
    t0 = time.perf_counter()
    cands = mining.beam_search(g, params.beam, params.max_size, 0, params.min_support, np.inf)[: args.candidates]
    print(
        f"{args.dataset}: {args.images} images, V {g.n_nodes}, E {g.n_edges}, {len(cands)} candidates "
        f"({time.perf_counter() - t0:.1f} s)"
    )
    # edge index of (src, q) -> the nearest dst, the edge an instance uses
    edge_of = {(int(s), int(q), int(t)): i for i, (s, q, t) in enumerate(zip(g.src, g.q, g.dst))}
    ls = g.labels
    n_edge = g.n_edge
    elab = g.q % n_edge
    fast, exact, bound, disjoint = [], [], [], []
    t0 = time.perf_counter()
    for c in cands:
        inst = mining.instances(g, c.centre, c.pairs)
        keep = mdl.greedy_disjoint(inst)
        inst = inst[keep]
        ie = np.array(
            [[edge_of[(int(row[0]), int(q), int(row[k + 1]))] for k, q in enumerate(c.pairs)] for row in inst]
        ).reshape(len(inst), len(c.pairs))
        n = 1 + len(c.pairs)
        val, *_ = mdl.exact_value(ls, g.src, g.dst, elab, inst, ie, np.zeros(n - 1, int), np.arange(1, n))
        exact.append(val)
        fast.append(c.value)
        bound.append(min(c.support, mining.disjoint_bound(c.centre, c.pairs, n_edge, np.bincount(ls).tolist())))
        disjoint.append(len(inst))
    fast, exact, bound, disjoint = map(np.asarray, (fast, exact, bound, disjoint))
    rel = np.abs(fast - exact) / exact
    rho = spearmanr(fast, exact).statistic
    print(f"exact values in {time.perf_counter() - t0:.1f} s")
    print(
        "| dataset | images | candidates | median rel. error | p90 | Spearman (ranking) | instance bound / greedy "
        "| compress fast | compress exact |"
    )
    print(
        f"| {args.dataset} | {args.images} | {len(cands)} | {np.median(rel):.3f} | {np.quantile(rel, 0.9):.3f} "
        f"| {rho:.2f} | {np.mean(bound / np.maximum(disjoint, 1)):.2f} | {(fast < 1).sum()} | {(exact < 1).sum()} |"
    )
    best_fast, best_exact = int(np.argmin(fast)), int(np.argmin(exact))
    print(
        f"best by fast: #{best_fast} (exact {exact[best_fast]:.4f}); best by exact: #{best_exact} "
        f"(exact {exact[best_exact]:.4f}, fast {fast[best_exact]:.4f})"
    )


if __name__ == "__main__":
    main()
