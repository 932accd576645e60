"""Paired A/B of the view a test candidate is scored in (thesis 5.5), on a finished run's trained networks: today's
random view per candidate (the view the dataset row carries), the scene's reference view (the trial's protocol,
5.6), and the mean over all of the scene's views.  Same networks, same candidates, same outcomes; only the image and
the camera frame of the grasp vector change.  Prints, per network and protocol, the accuracy, the mean
within-scene AUC and the top-1 / top-5 success over the test scenes (pipeline.grasping.evaluation.diagnostics), and
the paired top-1 difference against the random view (exact McNemar over scenes).

    .venv/bin/python benchmarks/ab_scoring_view.py RUN_DIR [--models em1 em2]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import torch  # noqa: E402
from statsmodels.stats.contingency_tables import mcnemar  # noqa: E402

from pipeline.core.formats import read_parquet  # noqa: E402
from pipeline.grasping.evaluation import diagnostics as D  # noqa: E402
from pipeline.grasping.evaluative import dataset as DS  # noqa: E402
from pipeline.grasping.evaluative import model_files as MF  # noqa: E402
from pipeline.grasping.evaluative import training as TRN  # noqa: E402


def in_view(grasps: pd.DataFrame, cands: pd.DataFrame, cams: pd.DataFrame, view: np.ndarray) -> pd.DataFrame:
    """The dataset rows with each candidate moved to `view` (its grasp vector in that view's camera frame)."""
    g = grasps.copy()
    g["view"] = view.astype(np.int32)
    m = g[["scene_id", "candidate_id", "view"]].merge(cands, on=["scene_id", "candidate_id"], how="left")
    m = m.merge(cams, on=["scene_id", "view"], how="left", validate="many_to_one")
    wps, eye, quat = (np.stack(m[c].to_numpy()) for c in ("waypoints", "eye", "quat"))
    g["grasp"] = list(DS.grasp_vectors(wps, eye, quat, g["grasp_type_index"].to_numpy()))
    return g


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path)
    ap.add_argument("--models", nargs="+", default=["em1", "em2"])
    args = ap.parse_args()
    torch.set_num_threads(2)
    r = args.run / "results/grasping"
    grasps = read_parquet(r / "dataset/test.parquet")
    views = read_parquet(r / "dataset/test_views.parquet")
    cands = pd.concat([read_parquet(f) for f in sorted((r / "candidates/test").glob("*.parquet"))])
    cands = cands[["scene_id", "candidate_id", "waypoints"]]
    scene_views = pd.concat([read_parquet(f, columns=["scene_id", "view", "eye", "quat", "reference"])
                             for f in sorted((r / "views/test").glob("*.parquet"))])  # fmt: skip
    cams = scene_views[["scene_id", "view", "eye", "quat"]]
    ref = scene_views[scene_views["reference"]].set_index("scene_id")["view"]
    n_views = int(scene_views.groupby("scene_id").size().max())
    protocols = {
        "random view (today)": grasps["view"].to_numpy(),
        "reference view": ref.loc[grasps["scene_id"]].to_numpy(),
    }
    test = grasps.drop(columns=["grasp"])
    rows, top1 = [], {}
    for name in args.models:
        model = MF.load_model(r / f"models/{name}.pt")
        scores = {}
        for proto, view in protocols.items():
            scores[proto] = TRN.predict(model, DS.grasp_data(in_view(grasps, cands, cams, view), views))
        per_view = [TRN.predict(model, DS.grasp_data(in_view(grasps, cands, cams, np.full(len(grasps), v)), views))
                    for v in range(n_views)]  # fmt: skip
        scores["mean over views"] = np.mean(per_view, axis=0)
        d = D.diagnostics(test, {**scores, "GM log-likelihood": test["log_likelihood"].to_numpy(float)})
        for proto, s in scores.items():
            acc = float(((s >= 0.5) == test["label"].astype(bool)).mean())
            row = d[d["method"] == proto].iloc[0]
            rows.append({"network": name, "protocol": proto, "accuracy": acc, "auc": row.auc,
                         "auc_95": f"{row.auc_lo:.3f}-{row.auc_hi:.3f}", "top1": row.top1, "top5": row.top5})  # fmt: skip
            top1[(name, proto)] = D.top_k(D.ranked_by(test, s), 1)
        gm = d[d["method"] == "GM log-likelihood"].iloc[0]
        rows.append({"network": name, "protocol": "(GM log-likelihood)", "accuracy": np.nan, "auc": gm.auc,
                     "auc_95": f"{gm.auc_lo:.3f}-{gm.auc_hi:.3f}", "top1": gm.top1, "top5": gm.top5})  # fmt: skip
    out = pd.DataFrame(rows)
    print(f"{len(test)} kept test grasps, {test['scene_id'].nunique()} scenes, {n_views} views per scene; {args.run}")
    print(out.to_markdown(index=False, floatfmt=".3f"))
    for name in args.models:
        a, b = top1[(name, "random view (today)")], top1[(name, "reference view")]
        table = pd.crosstab(a, b).reindex(index=[False, True], columns=[False, True], fill_value=0).to_numpy()
        print(
            f"{name}: top-1 reference - random view = {b.mean() - a.mean():+.3f} over {len(a)} scenes; "
            f"b = {table[0, 1]}, c = {table[1, 0]}, exact McNemar p = {mcnemar(table, exact=True).pvalue:.3f}"
        )


if __name__ == "__main__":
    main()
