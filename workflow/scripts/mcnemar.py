"""collect_trial: the paired outcomes of every shard, Table 5.5's McNemar tests, the Figure 5.14 counterpart (5.6)."""

import pandas as pd

from pipeline.core.atomic import atomic_path
from pipeline.core.formats import read_parquet, save_figure
from pipeline.core.stage import Stage
from pipeline.grasping.evaluation import mcnemar as MC
from pipeline.grasping.evaluation import paired_outcomes as PO
from pipeline.grasping.evaluation import trial as TRIAL
from pipeline.grasping.evaluation import trial_methods as TM
from pipeline.reporting import thesis_values as TV

smk = snakemake  # noqa: F821
stage = Stage(smk, "collect_trial")
outcomes = pd.concat([read_parquet(p) for p in smk.input.outcomes], ignore_index=True)
views = pd.concat([read_parquet(p) for p in smk.input.views], ignore_index=True)
cands = pd.concat([read_parquet(p) for p in smk.input.candidates], ignore_index=True)
stage.write_parquet(outcomes, smk.output.outcomes, TRIAL.TRIAL_OUTCOME_SCHEMA)
table = MC.compare(PO.paired(outcomes), TM.PAIRS, TV.TABLE_5_5_EFFECT, thesis=TV.TABLE_5_5, thesis_p=TV.TABLE_5_5_P)
stage.write_parquet(table, smk.output.mcnemar)
with atomic_path(smk.output.markdown) as tmp:
    tmp.write_text(MC.markdown(table, TM.METHOD_NAMES))
first = "gea1" if "gea1" in set(outcomes["method"]) else "random"
fig = PO.figure_disagreements(outcomes, views, cands, first, "gm", int(smk.params.figure_scenes))
save_figure(fig, smk.output.figure)
stage.log.info(
    "McNemar:\n%s", table[["first", "second", "scenes", "first_only", "second_only", "p_chi2_cc", "p_exact"]]
)
