"""demo_check: each demonstration re-executed on its own object under small pose noise, as a user would check it
(5.2.5's example grasps; pipeline.grasping.evaluation.demo_check): success of N trials, Wilson interval, failures."""

from pipeline.core.formats import read_parquet
from pipeline.core.stage import Stage
from pipeline.core.tables import to_markdown, write_markdown
from pipeline.grasping.evaluation import demo_check as DC
from pipeline.sim import catalog as CAT
from pipeline.sim import hand as H
from pipeline.sim import rollout as R

smk = snakemake  # noqa: F821 (injected by Snakemake)
stage = Stage(smk, "demo_check")
sim, cfg = smk.params.sim, smk.params.grasping["demo_check"]
timing = R.Timing.from_config(sim["executor"])
demos = read_parquet(smk.input.demos)
trials = DC.check_demonstrations(demos, cfg, stage.seed, physics=CAT.physics_kwargs(sim),
                                 hand_settings=H.HandSettings.from_config(sim["physics"]), timing=timing,
                                 threads=stage.threads)  # fmt: skip
table = DC.check_table(trials, timing.success_fraction * timing.lift_height)
table = table.merge(DC.recorded_facts(demos), on=["grasp_type", "object_id"], how="left")
for _, r in table.iterrows():
    stage.log.info("%s on %s: %d/%d (nominal %s)", r["grasp_type"], r["object_id"], r["successes"], r["trials"],
                   r["nominal_success"])  # fmt: skip
short = table.loc[table.success < float(cfg["target"]), "grasp_type"].tolist()
stage.log.info("below %.0f %%: %s", 100 * float(cfg["target"]), short or "none")
stage.write_parquet(trials, smk.output.trials)
stage.write_parquet(table, smk.output.table, below_target=short, **{k: cfg[k] for k in ("trials", "pos_noise_m",
                    "yaw_noise_deg", "target")})  # fmt: skip
notes = [f"Each demonstration re-run in its own settled scene with the object moved by U(+-{1000 * cfg['pos_noise_m']:.0f}"
         f" mm) per table axis and turned by U(+-{cfg['yaw_noise_deg']:g} deg) about the vertical, {cfg['trials']} "
         f"seeded trials; success = the executor's (lifted {timing.lift_height:g} m, held {timing.hold_s:g} s, 5.3.3); clean = also no table contact and "
         f"no contact at waypoint 0; nominal = the unperturbed replay; type's contacts = the grip's contacts make the type's "
         f"grasp; search share = the demonstrator's own re-placement trials (another draw) it succeeded in."]  # fmt: skip
write_markdown(to_markdown(DC.markdown_view(table, float(cfg["target"])), title="The demonstrations under pose noise",
                           notes=notes), smk.output.markdown)  # fmt: skip
