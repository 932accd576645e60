"""evaluate_generative: a Table 5.2 counterpart (5.5): per class the average and top-ranked grasp success of GM in
simulation on the test scenes (table collisions ignored), the random source beside it, Wilson intervals."""

import pandas as pd

from pipeline.core.formats import read_parquet, save_figure
from pipeline.core.stage import Stage
from pipeline.core.tables import to_markdown, write_markdown
from pipeline.grasping.evaluation import generative as GE
from pipeline.reporting import thesis_values as TV

smk = snakemake  # noqa: F821 (injected by Snakemake)
stage = Stage(smk, "evaluate_generative")
names = [k[: -len("_rollouts")] for k in smk.input.keys() if k.endswith("_rollouts")]
sources = {
    n: (pd.concat([read_parquet(p) for p in getattr(smk.input, f"{n}_rollouts")], ignore_index=True),
        pd.concat([read_parquet(p) for p in getattr(smk.input, f"{n}_candidates")], ignore_index=True))
    for n in names
}  # fmt: skip
table = GE.evaluate(sources, thesis=TV.table_5_2())
total = table[table.class_name == "Total"].iloc[0]
for n in names:
    stage.log.info("%s: average %d/%d = %.1f %% (%.1f-%.1f), top %d/%d = %.1f %% (%.1f-%.1f); %d ignored", n,
                   total[f"{n}_successes"], total[f"{n}_counted"], 100 * total[f"{n}_average"],
                   100 * total[f"{n}_average_lo"], 100 * total[f"{n}_average_hi"], total[f"{n}_top_successes"],
                   total[f"{n}_top_scenes"], 100 * total[f"{n}_top"], 100 * total[f"{n}_top_lo"],
                   100 * total[f"{n}_top_hi"], total[f"{n}_ignored"])  # fmt: skip
stage.write_parquet(table, smk.output.table, sources=names, thesis=TV.TABLE_5_2_SOURCE)
notes = [f"Test scenes executed by every source; table collisions and contact at waypoint 0 ignored (5.5). "
         f"Top = the best-ranked counted grasp per scene (random: its first). Thesis: {TV.TABLE_5_2_SOURCE}."]  # fmt: skip
md = to_markdown(GE.markdown_view(table, tuple(names)), title="GM grasp success in simulation (Table 5.2)", notes=notes)
write_markdown(md, smk.output.markdown)
save_figure(GE.figure(table, tuple(names)), smk.output.figure)
