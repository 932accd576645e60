"""evaluate_simulation: the simulated evaluation of 5.5 on the test scenes: Tables 5.3-5.4 (counts, recalls),
prediction accuracy, top-ranked grasp success of GM, GEA1, GEA2 and the random source with 95 % Wilson intervals,
Figure 5.12 (success against rank) and per-class top-grasp success; the thesis's numbers beside; all of the first
training seed's networks, and per network the mean and spread over the training seeds (evaluative.seeds) of AUC,
top-1, top-5 and accuracy."""

import pandas as pd

from pipeline.core.formats import read_parquet, save_figure
from pipeline.core.stage import Stage
from pipeline.core.tables import to_markdown, write_markdown
from pipeline.grasping.evaluation import diagnostics as D
from pipeline.grasping.evaluation import simulated as SE
from pipeline.grasping.evaluative import multiview as MV
from pipeline.reporting import thesis_values as TV

smk = snakemake  # noqa: F821 (injected by Snakemake)
stage = Stage(smk, "evaluate_simulation")
test = read_parquet(smk.input.grasps).drop(columns=["grasp", "patch"], errors="ignore")
preds = {k[len("pred_") :]: read_parquet(v) for k, v in smk.input.items() if k.startswith("pred_")}
random = None
if "random_rollouts" in smk.input.keys():
    cat = lambda key: pd.concat([read_parquet(p) for p in smk.input[key]], ignore_index=True)  # noqa: E731
    random = (cat("random_rollouts"), cat("random_candidates"))
thesis = TV.simulated_evaluation()
threshold = smk.params.evaluative["threshold"]
seeds = [int(k) for k in smk.params.seeds]
by_seed = {seeds[0]: preds} | {k: {m: read_parquet(smk.input[f"seed{k}_test_{m}"]) for m in preds} for k in seeds[1:]}
# the thresholds beside 0.5 come from the training split and each seed's validation predictions only (5.5's
# balanced training puts 0.5 at a 50 % prior): simulated.accuracy_thresholds; one row per grasp (its own view)
train = MV.own_views(read_parquet(smk.input.train).drop(columns=["grasp", "patch"]))[["part", "label", "weight"]]
val_key = lambda k, m: f"val_{m}" if k == seeds[0] else f"seed{k}_val_{m}"  # noqa: E731
balance = smk.params.evaluative["balance"]
by_seed_thr = {k: SE.accuracy_thresholds(train, {m: read_parquet(smk.input[val_key(k, m)]) for m in preds}, balance)
               for k in seeds}  # fmt: skip
thresholds = {n: {k: t[n] for k, t in by_seed_thr.items()} for n in by_seed_thr[seeds[0]]}
tables = SE.evaluate(test, preds, random, threshold=threshold, thesis=thesis, thresholds=by_seed_thr[seeds[0]])
spread = D.seed_spread(D.seed_metrics(test, by_seed, threshold, thresholds))
for _, r in tables["confusion"].iterrows():
    extra = "".join(f", {SE.ACCURACY_NAMES[n]} {100 * r[f'accuracy_{n}']:.1f} % at {r[f'threshold_{n}']:.3f}"
                    for n in SE.ACCURACY_NAMES if f"accuracy_{n}" in r)  # fmt: skip
    stage.log.info("%s: accuracy %.1f %% at %.2f%s; majority %.1f %%", r.model, 100 * r.accuracy, threshold, extra,
                   100 * r.majority)  # fmt: skip
for _, r in tables["top_grasp"].iterrows():
    stage.log.info("%s: top grasp %d/%d = %.1f %% (%.1f-%.1f)", r.method, r.top_successes, r.top_scenes,
                   100 * r.top_rate, 100 * r.top_lo, 100 * r.top_hi)  # fmt: skip
meta = dict(thesis=[TV.CONFUSION_SOURCE, TV.TOP_GRASP_SOURCE], models=list(preds))
for key in ("confusion", "top_grasp", "rank_curve", "per_class"):
    stage.write_parquet(tables[key], smk.output[key], **meta)
stage.write_parquet(tables["simulation"], smk.output.table, **meta)
stage.write_parquet(spread, smk.output.seeds, models=list(preds), seeds=seeds)
md = [to_markdown(SE.top_markdown(tables["top_grasp"]), title="Top-ranked grasp success on the test scenes (5.5)",
                  notes=[f"Scenes with at least one kept grasp. Thesis: {TV.TOP_GRASP_SOURCE}."]),
      "## Grasp success predictions (Tables 5.3-5.4)", "", *SE.confusion_markdown(tables["confusion"], thesis["confusion"], thesis["source"]),
      to_markdown(D.seed_markdown(spread), title=f"Over the {len(seeds)} training seeds {seeds} (test scenes)",
                  notes=[f"The rows above are seed {seeds[0]}'s. Per network: mean (min-max) and sample sd over the "
                         f"seeds; accuracy at p_success >= {threshold} (the thesis's), prior-shifted (the training "
                         "split's success odds over the balanced loss's, Saerens et al. 2002) and at the threshold "
                         "that maximises the seed's validation accuracy; majority: predicting the more frequent "
                         "class everywhere."])]  # fmt: skip
write_markdown(md, smk.output.markdown)
save_figure(SE.rank_figure(tables["rank_curve"]), smk.output.figure)
save_figure(SE.per_class_figure(tables["per_class"]), smk.output.per_class_figure)
