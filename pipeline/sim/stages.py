"""The simulation stages' bodies (thesis Sections 5.3.3 and 5.4): sample_scenes, render_views, rollout.

(The generate_grasps body is pipeline.grasping.generative.sources.generate_candidates.)  Each function takes plain inputs (tables, the `sim` config section, a numpy Generator) and returns tables, so the
`workflow/scripts/*.py` adapters stay recipes and the stages are testable without Snakemake.  Artifact schemas:
`scenes.SCENE_SCHEMA`, `VIEW_SCHEMA`, `candidates.CANDIDATE_SCHEMA`, `rollout.OUTCOME_SCHEMA` (+ scene columns).
"""

from __future__ import annotations

import functools
import logging
import math
import os
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa

from pipeline.core.mcap import McapLog
from pipeline.core.stage import progress
from pipeline.sim import camera as C
from pipeline.sim import candidates as K
from pipeline.sim import depth_noise as DN
from pipeline.sim import hand as H
from pipeline.sim import rollout as R
from pipeline.sim import rollout_mcap as RM
from pipeline.sim import scene_sampling as SAMP
from pipeline.sim import scenes as S
from pipeline.sim.catalog import object_source, physics_kwargs
from pipeline.sim.views import camera_record, decode_image, view_record

LOG = logging.getLogger("pipeline.sim")


# ----------------------------------------------------------------------------------------------
# Primitive object set: lets the DAG run before (or without) the objects stage
# ----------------------------------------------------------------------------------------------


# ----------------------------------------------------------------------------------------------
# Stages
# ----------------------------------------------------------------------------------------------
def sample_scenes(
    catalog: pd.DataFrame, sim: Mapping[str, Any], split: str, shard: int, rng: np.random.Generator, seed: int = 0
) -> pd.DataFrame:
    """The scene draws of one shard (no physics: `settle_scenes` completes the rows)."""
    ranges = SAMP.SceneRanges.from_config({**sim["scenes"], "views": sim["views_per_scene"]})
    return SAMP.sample_scenes(
        catalog, int(sim["scenes_per_shard"]), rng, split=split, shard=shard, ranges=ranges, seed=seed
    )


def settle_scenes(
    scenes: pd.DataFrame, sim: Mapping[str, Any], root: str | Path = ".", log: logging.Logger = LOG
) -> pd.DataFrame:
    """Every scene's object dropped onto its support and settled (`scenes.settle`, config `sim.settle`, the
    rollouts' physics): the settled-state columns that render_views and rollout rebuild the scene from."""
    settings = S.Settle.from_config(sim["settle"])
    rows = [
        S.settle_row(row.to_dict(), object_source(row, root), physics_kwargs(sim), settings)
        for _, row in scenes.iterrows()
    ]
    out = pd.DataFrame(rows, columns=scenes.columns)
    if len(out):
        moved = [np.linalg.norm(np.subtract(r["settled_pos"][:2], [r["pos_x"], r["pos_y"]])) for r in rows]
        log.info(
            "settled %d/%d scenes at rest; settling moved objects by up to %.1f cm in x-y, took up to %.2f s",
            int(out["at_rest"].sum()),
            len(out),
            100 * max(moved),
            float(out["settled_after_s"].max()),
        )
    return out


def resolve_backend(name: str, gl: str = "egl") -> str:
    """`auto` -> gl when a MuJoCo GL context can be made (MUJOCO_GL set before mujoco's renderer loads), else ray."""
    if name == "ray":
        return "ray"
    os.environ.setdefault("MUJOCO_GL", gl)
    if name == "gl":
        return "gl"
    return "gl" if _gl_works() else "ray"


@functools.lru_cache(maxsize=1)
def _gl_works() -> bool:
    """Probe once per process (creating and dropping GL contexts repeatedly is what some drivers dislike)."""
    try:
        import mujoco

        m = mujoco.MjModel.from_xml_string("<mujoco><worldbody><geom size='1'/></worldbody></mujoco>")
        mujoco.Renderer(m, 8, 8).close()
        return True
    except Exception as err:  # no EGL/OSMesa here: the ray path needs no OpenGL
        LOG.warning("no OpenGL backend (%s); depth by ray casting", err)
        return False


def camera_scene(row: Mapping[str, Any], sim: Mapping[str, Any], root: str | Path = "."):
    """The scene without the hand, built for the configured camera: (scene, intrinsics)."""
    intr = C.Intrinsics.from_config(sim["camera"])
    scene = S.build_scene(
        row,
        object_source(row, root),
        with_hand=False,
        physics=physics_kwargs(sim),
        offscreen=(intr.width, intr.height),
        camera_fovy=intr.fovy_deg,
    )
    return scene, intr


def render_view(cam, sim, rng, scene_id, v, reference, eye, target, az, el, dist, with_cloud=True):
    """One view of the camera's scene: noise draws (the same for every backend), the full view, the object cloud
    with its PCA normals where `with_cloud`; (VIEW_SCHEMA row, the view)."""
    cam_cfg, intr, noise = sim["camera"], cam.intr, DN.NoiseModel.from_config(sim["noise"])
    size, crop, depth_range = int(cam_cfg["image_size"]), int(cam_cfg["crop"]), tuple(cam_cfg["depth_range"])
    fields = DN.noise_fields(rng, (intr.height, intr.width), noise)
    view = C.full_view(cam, eye, target, fields, noise, size, crop, depth_range)
    if with_cloud:
        cloud = C.object_cloud(cam, view.frame, view.depth, fields, noise, int(cam_cfg["normal_neighbours"]))
        pts, nrm = cloud["points"], cloud["normals"]
    else:
        pts = nrm = np.zeros((0, 3), np.float32)
    camera = camera_record(eye, view.frame.rot, target, az, el, dist, intr, cam.backend)
    return view_record(scene_id, v, reference, camera, view, fields, pts, nrm), view


def render_scene_views(
    row: Mapping[str, Any],
    sim: Mapping[str, Any],
    rng: np.random.Generator,
    backend: str = "ray",
    root: str | Path = ".",
    robot_view: bool = False,
) -> list[dict]:
    """All views of one scene: noisy depth -> object cloud (+ normals) and colourised image."""
    scene, intr = camera_scene(row, sim, root)
    eyes, targets = C.view_poses(row)
    az, el, dist = (list(row[k]) for k in ("cam_azimuth", "cam_elevation", "cam_distance"))
    views = list(range(len(eyes)))
    if robot_view:
        rc = SAMP.robot_camera(**{k: sim["robot_camera"][k] for k in ("azimuth", "elevation_deg", "distance")})
        eyes = np.vstack([eyes, S.camera_eye(rc["azimuth"], rc["elevation"], rc["distance"])])
        targets = np.vstack([targets, rc["target"]])
        az, el, dist = (
            az + [float(rc["azimuth"][0])],
            el + [float(rc["elevation"][0])],
            dist + [float(rc["distance"][0])],
        )
        views.append(-1)
    ref = int(row["reference_view"])
    out = []
    with C.DepthCamera(scene, intr, backend) as cam:
        cam.set_state(S.settled_qpos(scene))  # the settled state the grasps run on
        for i, v in enumerate(views):
            # clouds (and their PCA normals) only where they are stored
            with_cloud = sim["camera"]["clouds"] == "all" or v == ref
            rec, _ = render_view(cam, sim, rng, row["scene_id"], v, v == ref, eyes[i], targets[i], az[i], el[i],
                                 dist[i], with_cloud)  # fmt: skip
            out.append(rec)
    return out


ROLLOUT_SCHEMA = pa.schema(
    list(R.OUTCOME_SCHEMA)
    + [
        pa.field("object_id", pa.string()),
        pa.field("class_name", pa.string()),
        pa.field("grasp_type", pa.string()),
        pa.field("source", pa.string()),
        pa.field("view", pa.int32()),
        pa.field("wall_s", pa.float64()),
    ]
)


def run_rollouts(
    scenes: pd.DataFrame,
    cands: pd.DataFrame,
    sim: Mapping[str, Any],
    mcap_path: str | Path,
    root: str | Path = ".",
    log: logging.Logger = LOG,
    metadata: Mapping[str, str] | None = None,
) -> pd.DataFrame:
    """Execute every candidate in its scene; outcomes table; the first trajectories to MCAP."""
    timing = R.Timing.from_config(sim["executor"])
    keep_left = int(sim["mcap"]["grasps_per_shard"])
    tables = []
    t_ns = 0
    with (
        R.Executor(int(sim["threads"]), int(sim["executor"]["chunk"])) as ex,
        McapLog(mcap_path, metadata=metadata) as mcap,
    ):
        for _, row in progress(list(scenes.iterrows()), log, "rollout scenes"):
            sub = cands[cands["scene_id"] == row["scene_id"]]
            if sub.empty:
                continue
            t0 = time.perf_counter()
            scene = S.build_scene(
                row.to_dict(),
                object_source(row, root),
                physics=physics_kwargs(sim),
                hand_settings=H.HandSettings.from_config(sim["physics"]),
            )
            w, c = K.unpack(sub)
            res = ex.run(scene, w, c, timing, keep=keep_left, **R.exit_settings(sim["executor"]))
            wall = time.perf_counter() - t0
            if res.state is not None and keep_left > 0:
                t_ns = RM.log_trajectories(mcap, scene, res, t_ns, float(sim["mcap"]["rate_hz"]))
                keep_left -= len(res.state)
            out = res.outcomes
            out["candidate_id"] = sub["candidate_id"].to_numpy(np.int32)
            out["object_id"], out["class_name"] = str(row["object_id"]), str(row["class_name"])
            out["grasp_type"] = sub["grasp_type"].to_numpy()
            out["source"] = sub["source"].to_numpy()
            out["view"] = sub["view"].to_numpy(np.int32)
            out["wall_s"] = wall / len(sub)
            tables.append(out)
            n_unstable = int((out["outcome"] == "unstable").sum())
            if n_unstable:
                log.warning("scene %s: %d unstable rollouts (recorded, not fatal)", row["scene_id"], n_unstable)
            n_start = int(out["start_contact"].sum())
            if n_start:
                log.info("scene %s: %d grasps start in contact with the object (not counted)", row["scene_id"], n_start)
    if not tables:
        return pd.DataFrame({f.name: pd.Series(dtype=object) for f in ROLLOUT_SCHEMA})
    return pd.concat(tables, ignore_index=True)


# ----------------------------------------------------------------------------------------------
# Figures
# ----------------------------------------------------------------------------------------------
def figure_colourised(views: pd.DataFrame, n: int = 4):
    """Figure 5.4 style: colourised images (depth, mean and Gaussian curvature as RGB) of a few scenes."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    refs = views[views["reference"]].head(n)
    k = max(len(refs), 1)
    fig, axes = plt.subplots(1, k, figsize=(3 * k, 3.2), squeeze=False)
    for ax, (_, row) in zip(axes[0], refs.iterrows()):
        ax.imshow(decode_image(row))
        ax.set_title(str(row["scene_id"]), fontsize=8)
    for ax in axes[0]:
        ax.axis("off")
    fig.suptitle("Colourised depth images (R depth, G mean curvature, B Gaussian curvature)", fontsize=9)
    return fig


def figure_cameras(scene: Mapping[str, Any], robot: Mapping[str, Any] | None = None):
    """Figure 5.8 style: sampled camera positions (green), gaze (purple), reference view (blue), robot (red)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    eyes, targets = C.view_poses(scene)
    fig = plt.figure(figsize=(6, 5))
    ax = fig.add_subplot(projection="3d")
    ref = int(scene["reference_view"])
    gaze = targets - eyes
    gaze = gaze / np.linalg.norm(gaze, axis=1, keepdims=True) * 0.12
    ax.quiver(eyes[:, 0], eyes[:, 1], eyes[:, 2], gaze[:, 0], gaze[:, 1], gaze[:, 2], color="purple", lw=1)
    others = np.arange(len(eyes)) != ref
    ax.scatter(*eyes[others].T, color="green", s=20, label="sampled views")
    ax.scatter(*eyes[ref], color="blue", s=60, label="reference view")
    if robot is not None:
        reye = S.camera_eye(robot["azimuth"], math.radians(robot["elevation_deg"]), robot["distance"])
        ax.scatter(*reye, color="red", s=120, label="robot camera")
    sq = 0.05
    ax.plot([-sq, sq, sq, -sq, -sq], [-sq, -sq, sq, sq, -sq], [0] * 5, color="k", lw=0.8)
    ax.scatter([scene["pos_x"]], [scene["pos_y"]], [0], color="orange", s=40, marker="s", label="object")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.set_box_aspect((1, 1, 0.6))
    ax.legend(fontsize=7, loc="upper left")
    ax.set_title(f"Camera poses of scene {scene['scene_id']} ({scene['class_name']})", fontsize=9)
    return fig
