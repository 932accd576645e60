"""learn_generative: one GM model per (demonstrated grasp, view) pair, contact models of every hand link (Eq.
5.3-5.4, the 5.2.5 normal filter) and the hand configuration model (Eq. 5.5-5.6); 70 npz files + a summary."""

from pipeline.core.formats import read_metadata, read_parquet
from pipeline.core.stage import Stage
from pipeline.core.tables import to_markdown, write_markdown
from pipeline.grasping.generative import model as G
from pipeline.grasping.generative import stages as gm_stages

smk = snakemake  # noqa: F821 (injected by Snakemake)
stage = Stage(smk, "learn_generative")
params = G.GMParams.from_config(smk.params.gm)
demos = read_parquet(smk.input.demos)
views = read_parquet(smk.input.views)
models = gm_stages.learn_models(demos, views, params, log=stage.log)
gm_stages.save_models(models, smk.output.models)
summary = G.models_summary(models)
types = sorted({m.grasp_type for m in models})
stage.log.info("%d models of %d grasp types (%s); demonstrations not found: %s", len(models), len(types), types,
               read_metadata(smk.input.demos).get("not_found"))  # fmt: skip
stage.write_parquet(summary, smk.output.summary, models=len(models), grasp_types=types)
per_model = summary.pivot_table(index=["grasp_type", "view"], columns="link", values="n_points", aggfunc="sum")
write_markdown(
    to_markdown(per_model.reset_index(), title="GM models: contact points per (grasp, view) and link (5.2.5)",
                notes=[f"{len(models)} models of {len(types)} grasp types; 0 = no contact model for that link"]),
    smk.output.markdown,
)  # fmt: skip
