"""build_dataset[split]: the evaluative networks' grasp dataset (5.3, 5.3.3, 5.5): kept executed grasps in their
view's camera frame with one-hot types and labels, the split's views once, exclusion counts and a summary."""

import pandas as pd

from pipeline.core.formats import read_parquet
from pipeline.core.stage import Stage
from pipeline.core.tables import to_markdown, write_markdown
from pipeline.grasping.evaluative import dataset as DS
from pipeline.grasping.evaluative import inputs as INP
from pipeline.grasping.evaluative import multiview as MV
from pipeline.grasping.evaluative import patches as PT

smk = snakemake  # noqa: F821 (injected by Snakemake)
split = smk.wildcards.split
stage = Stage(smk, "build_dataset", split)
params = smk.params.evaluative
# not the clouds: none needed; the camera columns place the object crop
view_cols = ["scene_id", "view", "reference", "eye", "quat", *INP.CAMERA_COLUMNS, "image_size", "image"]
read = lambda key, cols=None: pd.concat([read_parquet(p, cols) for p in smk.input[key]], ignore_index=True)  # noqa: E731
views, candidates = read("views", view_cols), read("candidates")  # the multi-view pairs below reuse both
built = DS.build_split(split, read("scenes"), views, candidates, read("rollouts"), read_parquet(smk.input.catalog),
                      params, stage.rng())  # fmt: skip
c = built.counts
stage.log.info("%s: %d executed, %d kept, %d excluded (table %d, start contact %d, unstable %d, dropped %d)", split,
               c["executed"], c["kept"], c["excluded"], c["excluded_table_collision"], c["excluded_start_contact"],
               c["excluded_unstable"], c["excluded_dropped"])  # fmt: skip
for _, r in built.summary.iterrows():
    stage.log.info("  %s: %d scenes, %d grasps, %d successes (%.1f %%)", r.part, r.scenes, r.grasps, r.successes,
                   100 * r.success_rate)  # fmt: skip
meta = dict(counts=c, balance=params["balance"], val_fraction=params["val_fraction"])
grasps, k = built.grasps, int(params.get("train_views", 1))
if split == "train" and k > 1:  # multi-view pairs of the train part (beyond the thesis; multiview.py)
    cams = views[["scene_id", "view", "eye", "quat"]]
    grasps = MV.pair_views(grasps, candidates[["scene_id", "candidate_id", "waypoints"]],
                           cams[cams["view"] >= 0], k, stage.rng("train_views"),
                           crop_mode=INP.crop_params(params["crop"])["mode"])  # fmt: skip
    stage.log.info("train part: each grasp in %d views, %d rows", k, int((grasps["part"] == "train").sum()))
    meta["train_views"] = k
stage.write_parquet(grasps, smk.output.grasps, MV.schema_of(grasps), **meta)
crop = INP.crop_params(params["crop"])  # read back by train (into the model file, for the trial), as is the patch
patch = PT.patch_params(params.get("patch"))
stage.write_parquet(built.views, smk.output.views, DS.DATASET_VIEW_SCHEMA, image_size=params["image_size"], crop=crop,
                    patch=patch)  # fmt: skip
stage.write_parquet(built.summary, smk.output.summary, DS.SUMMARY_SCHEMA, **meta)
counts = pd.DataFrame([{"count": k, "grasps": v} for k, v in c.items()])
notes = [f"Kept: counted by the rollout (no table collision, no contact at waypoint 0, not unstable) and not dropped "
         f"(5.5). Balance of train / val: `{params['balance']}`; test as collected. Grasp types outside the ten "
         f"(the random source's `power`): all-zero one-hot, {c['type_unknown']} grasps."]  # fmt: skip
md = to_markdown(built.summary, title=f"Evaluative dataset, {split} split", notes=notes)
write_markdown([md, to_markdown(counts, title="Exclusions")], smk.output.markdown)
