"""failure_table: where GM's grasps fail, per class and grasp type, beside the random source on the same test
scenes (5.3.3's phases; the measurement behind Table 5.2's gap): success with Wilson intervals, the oracle, the
failure split (pipeline.grasping.evaluation.failures)."""

import pandas as pd

from pipeline.core.formats import read_parquet, save_figure
from pipeline.core.stage import Stage
from pipeline.core.tables import to_markdown, write_markdown
from pipeline.grasping.evaluation import failures as FL
from pipeline.reporting import thesis_values as TV

smk = snakemake  # noqa: F821 (injected by Snakemake)
stage = Stage(smk, "failure_table")
names = [k[: -len("_rollouts")] for k in smk.input.keys() if k.endswith("_rollouts")]
sources = {n: pd.concat([read_parquet(p) for p in getattr(smk.input, f"{n}_rollouts")], ignore_index=True)
           for n in names}  # fmt: skip
need = float(smk.params.success_fraction) * float(smk.params.lift_height)
table = FL.failure_table(sources, need)
for _, r in table[table.class_name == "Total"].iterrows():
    stage.log.info("%s: %d/%d successes; failures %s; pushed %s", r["source"], r["successes"], r["counted"],
                   {f: int(r[f]) for f in FL.FAILURES}, r["pushed"])  # fmt: skip
stage.write_parquet(table, smk.output.table, sources=names, push_m=FL.PUSH_M, need_m=need)
notes = [f"Test scenes executed by every source; counted grasps as in Table 5.2 (table contact and contact at "
         f"waypoint 0 ignored, 5.5). Oracle: share of scenes where any counted grasp of the row succeeded. Failure "
         f"shares are of the counted failures, one reason each in the order of the phases; pushed: the object moved "
         f"more than {100 * FL.PUSH_M:.0f} cm while the fingers closed (any reason). Thesis: {TV.TABLE_5_2_SOURCE}."]  # fmt: skip
views = FL.markdown_views(table, TV.table_5_2())
md = [to_markdown(v, title=f"Where the grasps fail, {k}", notes=notes if i == 0 else ())
      for i, (k, v) in enumerate(views.items())]  # fmt: skip
write_markdown(md, smk.output.markdown)
save_figure(FL.figure(table), smk.output.figure)
