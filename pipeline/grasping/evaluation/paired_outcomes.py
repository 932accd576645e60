"""The paired trial's outcomes collected (thesis Section 5.6, Table 5.5, Figure 5.14): the wide table McNemar reads
(`paired`), the scenes where two methods disagree (`disagreements`) and the Figure 5.14 picture of them
(`figure_disagreements`).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from pipeline.core import transforms as T
from pipeline.grasping.evaluation.trial_methods import METHOD_NAMES
from pipeline.sim import candidates as K
from pipeline.sim import hand as H
from pipeline.sim import views as SV


def paired(outcomes: pd.DataFrame) -> pd.DataFrame:
    """One row per valid scene, one boolean success column per method (what `mcnemar.compare` reads)."""
    o = outcomes[outcomes["valid"].astype(bool)]
    return o.pivot_table(index="scene_id", columns="method", values="success", aggfunc="first").astype(bool)


def disagreements(outcomes: pd.DataFrame, first: str = "gea1", second: str = "gm") -> pd.DataFrame:
    """Scenes where `first` and `second` had different outcomes, `first`'s successes first (Figure 5.14's columns)."""
    wide = paired(outcomes)
    if first not in wide or second not in wide:
        return wide.iloc[0:0]
    d = wide[wide[first] != wide[second]].copy()
    d["first_wins"] = d[first]
    return d.sort_values("first_wins", ascending=False)


def figure_disagreements(
    outcomes: pd.DataFrame,
    views: pd.DataFrame,
    cands: pd.DataFrame,
    first: str = "gea1",
    second: str = "gm",
    n: int = 6,
):
    """Figure 5.14 style: per scene where the methods disagree (up to `n`, first's wins then its losses), the
    reference cloud seen from the robot camera with each method's executed grasp (its hand spheres at closing),
    green for success, red for failure; `second` on the top row, `first` below, as the thesis's rows."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from pipeline.grasping.generative.hand_geometry import hand_geometry

    geo = hand_geometry()
    d = disagreements(outcomes, first, second)
    wins, losses = d[d["first_wins"]], d[~d["first_wins"]]
    pickd = pd.concat([wins.head(max(n - min(len(losses), max(1, n // 6)), 0)), losses.head(max(1, n // 6))])
    pickd = pickd.head(n)
    cols = max(len(pickd), 1)
    fig, axes = plt.subplots(2, cols, figsize=(2.4 * cols, 5), squeeze=False)
    vrows = views.set_index("scene_id")
    for j, sid in enumerate(pickd.index):
        v = vrows.loc[sid]
        rot = T.quat_to_mat(np.asarray(v["quat"], float))
        pts, _ = SV.decode_cloud(v)
        cam = (pts - np.asarray(v["eye"])) @ rot  # camera frame: x right, y up, looking along -z
        for i, method in enumerate((second, first)):
            ax = axes[i, j]
            ax.scatter(cam[:, 0], cam[:, 1], s=0.3, c="k")
            o = outcomes[(outcomes["scene_id"] == sid) & (outcomes["method"] == method)].iloc[0]
            ok = bool(o["success"])
            if int(o["candidate_id"]) >= 0:
                c = cands[(cands["scene_id"] == sid) & (cands["candidate_id"] == o["candidate_id"])]
                w, cc = K.unpack(c)
                xp, xm = geo.fk(w[:, -1, H.POS], w[:, -1, H.QUAT], H.ctrl_to_joints(cc))
                centres = xp[0, geo.sphere_body] + np.einsum("sij,sj->si", xm[0, geo.sphere_body], geo.sphere_centre)
                hc = (centres - np.asarray(v["eye"])) @ rot
                ax.scatter(hc[:, 0], hc[:, 1], s=4, c="tab:green" if ok else "tab:red", alpha=0.6)
            ax.set_title(f"{METHOD_NAMES.get(method, method)}: {'success' if ok else o['outcome']}\n{sid}", fontsize=6)
            lo, hi = cam[:, :2].min(axis=0) - 0.12, cam[:, :2].max(axis=0) + 0.12  # the object and the hand near it
            ax.set_xlim(lo[0], hi[0])
            ax.set_ylim(lo[1], hi[1])
            ax.set_aspect("equal")
            ax.set_xticks([])
            ax.set_yticks([])
    if pickd.empty:
        for ax in axes.ravel():
            ax.axis("off")
        axes[0, 0].text(0.5, 0.5, f"no scene where {first} and {second} disagree", ha="center", fontsize=8)
    fig.suptitle(f"Figure 5.14 counterpart: scenes where {METHOD_NAMES.get(first, first)} and "
                 f"{METHOD_NAMES.get(second, second)} disagree (robot camera view; hand at closing)", fontsize=8)  # fmt: skip
    fig.tight_layout()
    return fig
