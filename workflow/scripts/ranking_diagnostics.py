"""ranking_diagnostics: per ranking of the kept test grasps (GM log-likelihood, EM1, EM2, grasp type alone,
random), the mean within-scene AUC, top-1 / top-5 success and the oracle ceiling (5.5), AUC per class and per grasp
type; science in pipeline.grasping.evaluation.diagnostics."""

from pipeline.core.formats import read_parquet, save_figure
from pipeline.core.stage import Stage
from pipeline.core.tables import to_markdown, write_markdown
from pipeline.grasping.evaluation import diagnostics as D

smk = snakemake  # noqa: F821 (injected by Snakemake)
stage = Stage(smk, "ranking_diagnostics")
test = read_parquet(smk.input.grasps).drop(columns=["grasp"])
train = read_parquet(smk.input.train)[["grasp_type", "label"]]
preds = {k[len("pred_") :]: read_parquet(v) for k, v in smk.input.items() if k.startswith("pred_")}
n_boot = int(smk.params.n_boot)
methods = D.scores(test, preds, train, seed=stage.seed)
table = D.diagnostics(test, methods, n_boot=n_boot, seed=stage.seed)
breakdown = D.auc_breakdown(test, methods, n_boot=n_boot, seed=stage.seed)
for _, r in table.iterrows():
    stage.log.info("%s: AUC %.3f over %d scenes, top-1 %.1f %%, top-5 %.1f %%, oracle %.1f %%", r.method, r.auc,
                   r.auc_scenes, 100 * r.top1, 100 * r.top5, 100 * r.oracle)  # fmt: skip
meta = dict(models=list(preds), n_boot=n_boot)
stage.write_parquet(table, smk.output.table, **meta)
stage.write_parquet(breakdown, smk.output.breakdown, **meta)
notes = ["Kept test grasps (the rows of Tables 5.3-5.4). AUC: mean over the scenes with both outcomes of the "
         "within-scene AUC, 95 % bootstrap interval over scenes. Top-k: share of scenes with a success among the k "
         "top-ranked (ties: GM's order), Wilson intervals. Oracle: scenes with any successful kept grasp."]  # fmt: skip
md = [to_markdown(D.diagnostics_markdown(table), title="Ranking diagnostics on the test scenes (5.5)", notes=notes),
      to_markdown(D.breakdown_markdown(breakdown), title="Within-scene AUC per class and per grasp type",
                  notes=["Mean AUC (scenes with both outcomes). Per grasp type: among a scene's grasps of that type."])]  # fmt: skip
write_markdown(md, smk.output.markdown)
save_figure(D.diagnostics_figure(table, D.top_k_curve(test, methods)), smk.output.figure)
