"""render_views[split, shard]: simulated depth views, object clouds, colourised images (5.3, Figs 5.4, 5.8, 5.9)."""

import os

smk = snakemake  # noqa: F821 (injected by Snakemake)
os.environ.setdefault("MUJOCO_GL", smk.params.sim["camera"]["gl"])  # before mujoco creates a GL context

import pandas as pd  # noqa: E402

from pipeline.core.formats import read_parquet, save_figure  # noqa: E402
from pipeline.core.stage import Stage, progress  # noqa: E402
from pipeline.sim import stages as SS  # noqa: E402
from pipeline.sim import views as SV  # noqa: E402

split, shard = smk.wildcards.split, int(smk.wildcards.shard)
stage = Stage(smk, "render_views", split, shard)
sim = smk.params.sim
backend = SS.resolve_backend(sim["camera"]["backend"], sim["camera"]["gl"])
stage.log.info("depth backend: %s (MUJOCO_GL=%s)", backend, os.environ.get("MUJOCO_GL"))
scenes = read_parquet(smk.input.scenes)
rows = []
for _, row in progress(list(scenes.iterrows()), stage.log, "render scenes"):
    rows += SS.render_scene_views(
        row.to_dict(), sim, stage.rng(row["scene_id"]), backend, robot_view=bool(sim["robot_view"])
    )
views = pd.DataFrame(rows, columns=SV.VIEW_SCHEMA.names)
stage.log.info("%d views; object pixels per view: median %d", len(views), int(views.n_object_pixels.median()))
stage.write_parquet(views, smk.output.table, SV.VIEW_SCHEMA, backend=backend)
save_figure(SS.figure_colourised(views, int(sim["figures"]["examples"])), smk.output.colourised)
save_figure(SS.figure_cameras(scenes.iloc[0].to_dict(), sim["robot_camera"]), smk.output.cameras)
