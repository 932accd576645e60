"""Learning curve of EM1 / EM2 (thesis 5.3, 5.5) by the number of training scenes: the train stage's call
(benchmarks/ab_train_views.py's train_and_score: the run's pretrained backbones, the config's `evaluative`
settings, the stage seed of each evaluative.seeds entry, training.train) on a seeded, nested subset of the train
part's scenes (fractions 0.25, 0.5, 1 by default; the subsets of seed entry k are one permutation's prefixes, drawn
per entry), with the validation part and the test split as they are. Scored as ranking_diagnostics does
(pipeline.grasping.evaluation.diagnostics): mean within-scene AUC on val and test, top-1 on test; GM's
log-likelihood row beside them. The fraction-1 rows are the run's own training recipe.

    nice -n 10 python benchmarks/curve_dataset_size.py RUN_DIR [--fractions 0.25 0.5 1] [--md out.md] [--csv out.csv]

Prints and (with --md) writes a markdown table: per network and fraction the mean ± 95 % t half-width over seeds.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import ab_train_views as AB  # noqa: E402

from pipeline.core.seeds import rng_for  # noqa: E402


def nested_scenes(scenes: np.ndarray, fractions: list[float], rng: np.random.Generator) -> dict[float, set]:
    """fraction -> the first round(fraction * n) scenes (at least one) of one seeded permutation: nested subsets."""
    order = rng.permutation(np.sort(np.asarray(scenes).astype(str)))
    return {f: set(order[: max(1, int(round(f * len(order))))]) for f in fractions}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path)
    ap.add_argument("--config", type=Path, default=Path(__file__).resolve().parents[1] / "config.yaml")
    ap.add_argument("--fractions", nargs="+", type=float, default=[0.25, 0.5, 1.0])
    ap.add_argument("--seeds", nargs="+", type=int, default=None, help="evaluative.seeds entries (default: all)")
    ap.add_argument("--models", nargs="+", default=["em1", "em2"])
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--csv", type=Path, default=None)
    ap.add_argument("--md", type=Path, default=None)
    a = ap.parse_args(argv)
    config, ds, data, train_rows = AB.setup(a.run, a.config, a.threads)
    seeds = a.seeds or [int(s) for s in config["evaluative"]["seeds"]]
    gm = AB.gm_scores(data)
    rows = []
    for s in seeds:
        subsets = nested_scenes(train_rows["scene_id"].unique(), a.fractions, rng_for(int(config["seed"]), "curve", s))
        for f in a.fractions:
            g = train_rows[train_rows["scene_id"].isin(subsets[f])].reset_index(drop=True)
            train = AB.views_data(g, ds / "train_views.parquet")
            for model in a.models:
                r = {"model": model, "fraction": f, "scenes": len(subsets[f]), "seed_index": s}
                r |= AB.train_and_score(config, ds, model, s, train, data)
                rows.append(r)
                print(
                    " ".join(f"{c}={v:.4f}" if isinstance(v, float) else f"{c}={v}" for c, v in r.items()), flush=True
                )
                if a.csv:
                    pd.DataFrame(rows).to_csv(a.csv, index=False)
    df = pd.DataFrame(rows)
    table = df.groupby(["model", "fraction", "scenes"])[[*AB.METRICS, "cpu_s"]].agg(AB.mean_t).reset_index()
    gm_row = {"model": "GM (log-likelihood)", "fraction": np.nan, "scenes": np.nan}
    gm_row |= {m: f"{gm[m]:.3f}" for m in AB.METRICS} | {"cpu_s": ""}
    table = pd.concat([table, pd.DataFrame([gm_row])], ignore_index=True)
    md = (f"Learning curve by training scenes ({a.run}; mean ± 95 % t half-width over seed entries {seeds}; "
          f"val {len(data['val'])} grasps, test {len(data['test'])} grasps)\n\n" + table.to_markdown(index=False))  # fmt: skip
    print("\n" + md)
    if a.md:
        a.md.write_text(md + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
