"""pretrain_backbone[model]: the `pretrain` initialisation: the backbone of EM1 (VGG-16) or EM2 (ResNet-50) trained
to predict the object class of the training views (validation: the views of the validation scenes), with
evaluative.pretrain.task `class_map` also their coarse depth / curvature map, its state dict in torchvision's layout
for train[model] to load and freeze."""

from pathlib import Path

from pipeline.core.stage import Stage
from pipeline.grasping.evaluative import dataset as DS
from pipeline.grasping.evaluative import model_files as MF
from pipeline.grasping.evaluative import pretraining as PRE
from pipeline.grasping.evaluative import training as TRN
from pipeline.objects.classes import CLASSES

smk = snakemake  # noqa: F821 (injected by Snakemake)
model = smk.wildcards.model
stage = Stage(smk, "pretrain_backbone", model)
p = smk.params.evaluative
pre = p["pretrain"]
rng = stage.rng()
train = DS.views_only(
    DS.load_grasp_data(smk.input.grasps, smk.input.views, "train", all_views=True), pre["max_views"], rng
)
val = DS.views_only(DS.load_grasp_data(smk.input.grasps, smk.input.views, "val", all_views=True), pre["max_views"], rng)
config = TRN.TrainConfig(epochs=pre["epochs"], batch_size=pre["batch_size"], lr=pre["lr"], patience=0,
                        seed=stage.seed, threads=p["threads"])  # fmt: skip
state, metrics = PRE.pretrain_backbone(model, p["width"], p["image_size"], train, val, config, n_classes=len(CLASSES),
                                      checkpoint=smk.params.checkpoint, logger=stage.log, task=pre["task"])  # fmt: skip
MF.save_state(smk.output.weights, state, {"model": model, "width": p["width"], "image_size": p["image_size"],
                                           "views": len(train.images), "val_views": len(val.images)})  # fmt: skip
stage.write_parquet(metrics, smk.output.table, model=model, views=len(train.images), val_views=len(val.images))
Path(smk.params.checkpoint).unlink(missing_ok=True)  # done: a later run with other settings starts afresh
