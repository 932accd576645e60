"""Stage bodies of the generative model's stages (Section 5.2.5; docs/generative.md, "Stages"): learning the
(grasp, view) models from the demonstrations and their views (`learn_models`), and GM candidates for every scene
of a shard from its reference view (`generate_gm`, the `gm` entry of `pipeline.grasping.generative.sources.SOURCES`).

Workflow scripts call these; they read and write plain tables and npz files, never Snakemake objects.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from pipeline.grasping.generative import generation as GN
from pipeline.grasping.generative import model as G
from pipeline.grasping.generative import surface as SF
from pipeline.sim.views import decode_cloud

LOG = logging.getLogger(__name__)

#: A reference cloud with fewer points than this gives the scene no GM candidates (the object is out of view).
MIN_CLOUD_POINTS = 30


def view_cloud(view: Mapping[str, Any], radius: float) -> tuple[int, SF.SurfaceCloud | None]:
    """A view row's cloud with its surface features (Eq. 5.1-5.2, normals towards the camera), and its point
    count; None under MIN_CLOUD_POINTS (too little seen to learn from or generate on)."""
    pts, _ = decode_cloud(view)
    if len(pts) < MIN_CLOUD_POINTS:
        return len(pts), None
    return len(pts), SF.surface_features(pts, eye=np.asarray(view["eye"]), radius=radius)


def learn_models(
    demos: pd.DataFrame, views: pd.DataFrame, params: G.GMParams, log: logging.Logger = LOG
) -> list[G.GraspModel]:
    """One model per (found demonstration, view) (5.2.5: 10 grasps x 7 views = 70): the view's cloud with its
    surface features (Eq. 5.1-5.2, normals towards the camera) and the demonstration as recorded
    (`Demonstration.from_record`, the grip at `params.grip_relation`)."""
    models = []
    for _, d in demos[demos["found"]].sort_values("grasp_type_index").iterrows():
        demo = G.Demonstration.from_record(d.to_dict(), params.grip_relation)
        rows = views[views["grasp_type_index"] == d["grasp_type_index"]].sort_values("view")
        for _, v in rows.iterrows():
            n, cloud = view_cloud(v, params.feature_radius)
            if cloud is None:
                log.warning("%s view %d: %d points, no model", d["grasp_type"], v["view"], n)
                continue
            m = G.learn_model(demo, cloud, view=int(v["view"]), model_id=model_id(d["grasp_type"], v["view"]),
                              params=params)  # fmt: skip
            models.append(m)
        log.info(
            "%s: %d views -> %d models",
            d["grasp_type"],
            len(rows),
            sum(m.grasp_type == demo.grasp_type for m in models),
        )
    return models


def model_id(grasp_type: str, view: int) -> str:
    """`<grasp type>-v<view>`, also the model's npz file name."""
    return f"{grasp_type}-v{int(view)}"


def save_models(models: Sequence[G.GraspModel], folder: str | Path) -> list[Path]:
    """Every model as `<folder>/<model_id>.npz` (no pickle)."""
    Path(folder).mkdir(parents=True, exist_ok=True)
    return [G.save_model(m, Path(folder) / f"{m.model_id}.npz") for m in models]


def load_models(folder: str | Path) -> list[G.GraspModel]:
    """The models of a learn_generative folder, in file-name order."""
    return [G.load_model(p) for p in sorted(Path(folder).glob("*.npz"))]


def generate_gm(
    scenes: pd.DataFrame,
    views: pd.DataFrame,
    sim: Mapping[str, Any],
    rng: np.random.Generator,
    *,
    models: Sequence[G.GraspModel] = (),
    gm: Mapping[str, Any] | None = None,
    log: logging.Logger = LOG,
) -> pd.DataFrame:
    """GM candidates of every scene (5.2.3-5.2.5, 5.3.3 step 3): generation on the scene's reference cloud (world
    frame, table top at z = 0; surface features computed here), ranked by log-likelihood; the
    `sim.candidates_per_scene` chosen by the two-stage selection of 5.2.5 are kept (executed by rollout), each
    associated with one of the scene's views at random."""
    if not models:
        raise ValueError("the gm candidate source needs models: learn_generative found no demonstration")
    params = G.GMParams.from_config(gm)
    n_select, n_views = int(sim["candidates_per_scene"]), int(sim["views_per_scene"])
    refs = views[views["reference"]].set_index("scene_id")
    tables, times, cpus, blind = [], [], [], []
    for _, row in scenes.iterrows():
        sid = str(row["scene_id"])
        t0, c0 = time.perf_counter(), time.process_time()
        n, cloud = view_cloud(refs.loc[sid], params.feature_radius)
        if cloud is None:
            log.warning("scene %s: %d points in the reference view, no GM candidates", sid, n)
            blind.append(sid)
            continue
        g = GN.generate(models, cloud, rng, params, n_select=n_select)
        view = rng.integers(0, n_views, len(g)).astype(np.int32)
        tables.append(GN.candidates_table(sid, g, view=view, selected_only=True))
        times.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
        log.info("scene %s: %d points, %d survivors, %d selected, best log-likelihood %.1f, %.1f s wall, %.1f s CPU",
                 sid, n, len(g), len(tables[-1]), float(g.log_likelihood[0]) if len(g) else np.nan, times[-1],
                 cpus[-1])  # fmt: skip
    if times:
        log.info("GM generation per scene (mean over %d): %.2f s wall, %.2f s CPU; %.1f s wall in all", len(times),
                 np.mean(times), np.mean(cpus), sum(times))  # fmt: skip
    if blind:
        log.warning("%d of %d scenes: reference view sees under %d points, no GM candidates (recorded as "
                    "scenes_without_cloud)", len(blind), len(scenes), MIN_CLOUD_POINTS)  # fmt: skip
    if not tables:
        out = pd.DataFrame({f.name: pd.Series(dtype=object) for f in GN.GM_CANDIDATE_SCHEMA})
    else:
        out = pd.concat(tables, ignore_index=True)
    out.attrs["scenes_without_cloud"] = blind  # sources.BLIND_KEY (docs/robustness.md)
    return out
