"""demonstrate: one successful, stable scripted grasp per grasp type on training objects, recorded as a human
demonstration would be, and 7 views of each demonstrated scene (thesis 5.2.5, Figure 5.3; docs/demonstration.md)."""

from pipeline.core.formats import save_figure
from pipeline.core.stage import Stage
from pipeline.grasping.generative import demo_views as DV
from pipeline.grasping.generative import demonstration as DEMO
from pipeline.sim import camera as C
from pipeline.sim import catalog as CAT
from pipeline.sim import depth_noise as DN
from pipeline.sim import hand as H
from pipeline.sim import rollout as R
from pipeline.sim import stages as SS

smk = snakemake  # noqa: F821 (injected by Snakemake)
stage = Stage(smk, "demonstrate")
sim, grasping = smk.params.sim, smk.params.grasping
catalog = CAT.load_catalog(smk.input.catalog)
cfg = DEMO.DemoConfig.from_config(grasping["demonstrate"])
res = DEMO.demonstrate(catalog, stage.seed, cfg, physics=CAT.physics_kwargs(sim),
                    hand_settings=H.HandSettings.from_config(sim["physics"]), timing=R.Timing.from_config(sim["executor"]),
                    log=stage.log)  # fmt: skip
found = res.demos.loc[res.demos.found, "grasp_type"].tolist()
missing = res.demos.loc[~res.demos.found, "grasp_type"].tolist()
stage.log.info("%d of %d grasp types demonstrated; not found: %s", len(found), len(res.demos), missing or "none")
meta = {"found": found, "not_found": missing}
stage.write_parquet(res.demos, smk.output.demos, DEMO.DEMO_SCHEMA, **meta)
stage.write_parquet(res.attempts, smk.output.attempts)
backend = SS.resolve_backend(grasping["demo_backend"])
views = DV.render_views(res.demos, stage.seed, backend=backend, intrinsics=C.Intrinsics.from_config(sim["camera"]),
                        noise=DN.NoiseModel.from_config(sim["noise"]),
                        normal_neighbours=int(sim["camera"]["normal_neighbours"]))  # fmt: skip
stage.log.info("%d views (%s), %d points on average", len(views), backend, views.n_points.mean() if len(views) else 0)
stage.write_parquet(views, smk.output.views, DV.DEMO_VIEW_SCHEMA, **meta)
save_figure(DV.figure_demonstrations(res.demos, views), smk.output.figure)
n = DV.write_mcap(smk.output.mcap, res.demos, res.trajectories, views, metadata={"seed": str(stage.seed)})
stage.log.info("wrote %s (%d messages) and %s", smk.output.mcap, n, smk.output.figure)
