"""ranking_diagnostics: per ranking of the kept grasps of the validation and the test scenes (GM log-likelihood, EM1,
EM2, grasp type alone, random), the mean within-scene AUC, top-1 / top-5 success and the oracle ceiling (5.5), AUC
per class and per grasp type, and per network the spread over the training seeds (evaluative.seeds); science in
pipeline.grasping.evaluation.diagnostics."""

import pandas as pd

from pipeline.core.formats import read_parquet, save_figure
from pipeline.core.stage import Stage
from pipeline.core.tables import to_markdown, write_markdown
from pipeline.grasping.evaluation import diagnostics as D
from pipeline.grasping.evaluative import multiview as MV

smk = snakemake  # noqa: F821 (injected by Snakemake)
stage = Stage(smk, "ranking_diagnostics")
seeds = [int(k) for k in smk.params.seeds]
# one row per grasp (its own view): evaluative.train_views' extra rows are EM1 / EM2's training input only
train_file = MV.own_views(read_parquet(smk.input.train).drop(columns=["grasp", "patch"], errors="ignore"))
models = [k[len("pred_") :] for k in smk.input.keys() if k.startswith("pred_")]
# split -> (its kept grasps, the rows the grasp-type regression is fitted on, the first seed's predictions): the
# validation scenes' regression sees the training part only; the test scenes' the whole training file, as before
splits = {
    "val": (train_file[train_file["part"] == "val"], train_file[train_file["part"] == "train"], "val_{}"),
    "test": (read_parquet(smk.input.grasps).drop(columns=["grasp", "patch"], errors="ignore"), train_file, "pred_{}"),
}
n_boot, threshold = int(smk.params.n_boot), float(smk.params.evaluative["threshold"])
tables, breakdowns, curves, per_seed = [], [], [], []
for split, (rows, fit, key) in splits.items():
    if rows.empty:  # no validation scene (val_fraction 0, or a profile with one training scene)
        stage.log.info("%s: no grasps, no diagnostics", split)
        continue
    preds = {m: read_parquet(smk.input[key.format(m)]) for m in models}
    methods = D.scores(rows, preds, fit[["grasp_type", "label"]], seed=stage.seed)
    tables.append(D.diagnostics(rows, methods, n_boot=n_boot, seed=stage.seed).assign(split=split))
    breakdowns.append(D.auc_breakdown(rows, methods, n_boot=n_boot, seed=stage.seed).assign(split=split))
    curves.append(D.top_k_curve(rows, methods).assign(split=split))
    by_seed = {seeds[0]: preds} | {k: {m: read_parquet(smk.input[f"seed{k}_{split}_{m}"]) for m in models}
                                   for k in seeds[1:]}  # fmt: skip
    per_seed.append(D.seed_metrics(rows, by_seed, threshold).assign(split=split))
first = lambda frames: pd.concat(frames, ignore_index=True).pipe(lambda d: d[["split", *d.columns[:-1]]])  # noqa: E731
table, breakdown, curve, per_seed = first(tables), first(breakdowns), first(curves), first(per_seed)
for _, r in table.iterrows():
    stage.log.info("%s %s: AUC %.3f over %d scenes, top-1 %.1f %%, top-5 %.1f %%, oracle %.1f %%", r.split, r.method,
                   r.auc, r.auc_scenes, 100 * r.top1, 100 * r.top5, 100 * r.oracle)  # fmt: skip
spread = D.seed_spread(per_seed, by=("split", "method"))
meta = dict(models=models, n_boot=n_boot, seeds=seeds)
stage.write_parquet(table, smk.output.table, **meta)
stage.write_parquet(breakdown, smk.output.breakdown, **meta)
stage.write_parquet(per_seed, smk.output.seeds, **meta)
notes = ["Kept grasps: test, the rows of Tables 5.3-5.4; val, the validation scenes of the training split (the "
         "grasp-type regression fitted on the training part only). Networks: the first training seed "
         f"({seeds[0]}). AUC: mean over the scenes with both outcomes of the within-scene AUC, 95 % bootstrap "
         "interval over scenes. Top-k: share of scenes with a success among the k top-ranked (ties: GM's order), "
         "Wilson intervals. Oracle: scenes with any successful kept grasp."]  # fmt: skip
md = [to_markdown(D.diagnostics_markdown(table), title="Ranking diagnostics on the validation and test scenes (5.5)",
                  notes=notes),
      to_markdown(D.seed_markdown(spread), title=f"Over the {len(seeds)} training seeds {seeds}",
                  notes=[f"Per network: mean (min-max) and sample sd over the seeds; accuracy at p_success >= {threshold}."]),
      to_markdown(D.breakdown_markdown(breakdown), title="Within-scene AUC per class and per grasp type",
                  notes=["Mean AUC (scenes with both outcomes). Per grasp type: among a scene's grasps of that type."])]  # fmt: skip
write_markdown(md, smk.output.markdown)
save_figure(D.diagnostics_figure(table, curve, per_seed), smk.output.figure)
