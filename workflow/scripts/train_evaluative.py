"""train[model]: EM1 / EM2 (5.3.1-5.3.2) trained with the weighted cross-entropy of Eq. 5.9 on the training part of
the dataset, early stopping on its validation scenes; a checkpoint every epoch (resumed after an interruption); the
weights of the epoch with the best validation metric (`evaluative.select_on`: mean within-scene AUC by default, or
the loss), the per-epoch metrics, the learning curve, and those weights' predictions on the validation part
(predictions/{model}/val.parquet, with the labels). train_seed runs it for evaluative.seeds after the first: network
seed 0 draws from the stage's own stream (seed, train, model), seed k > 0 from (seed, train, model, seed, k)."""

import json
from pathlib import Path

from pipeline.core.formats import read_metadata, save_figure
from pipeline.core.stage import Stage
from pipeline.core.stats import mean_scene_auc
from pipeline.grasping.evaluation import simulated as SE
from pipeline.grasping.evaluative import dataset as DS
from pipeline.grasping.evaluative import local_net as LN
from pipeline.grasping.evaluative import model_files as MF
from pipeline.grasping.evaluative import multiview as MV
from pipeline.grasping.evaluative import networks as EV
from pipeline.grasping.evaluative import training as TRN

smk = snakemake  # noqa: F821 (injected by Snakemake)
model_name = smk.wildcards.model
network_seed = int(smk.params.network_seed)
stage = Stage(smk, "train", model_name, *(("seed", network_seed) if network_seed else ()))
p = smk.params.evaluative
# EM-L: each grasp in its own view only (evaluative.train_views pairs EM1 / EM2's grasps with more; multiview.py)
load = MV.load_own_views if model_name == "eml" else DS.load_grasp_data
train, val = load(smk.input.grasps, smk.input.views, "train"), load(smk.input.grasps, smk.input.views, "val")
if model_name == "eml":  # EM-L sees each grasp's patch as its view (local_net.patch_data)
    train, val = LN.patch_data(train), LN.patch_data(val)
spec = EV.ModelSpec(name=model_name, width=p["width"], image_size=p["image_size"], init=p["init"])
if model_name == "eml":  # random init, no backbone
    model = LN.build_eml(spec, seed=stage.seed)
else:
    model = EV.build_model(spec, backbone=smk.input.get("backbone"), seed=stage.seed)
config = TRN.TrainConfig(epochs=p["epochs"], batch_size=p["batch_size"], lr=p["lr"], weight_decay=p["weight_decay"],
                        patience=p["patience"], seed=stage.seed, threads=p["threads"],
                        standardise_grasp=p["standardise_grasp"], select_on=p["select_on"])  # fmt: skip
state, metrics = TRN.train(model, train, val, config, checkpoint=smk.params.checkpoint, logger=stage.log)
views_meta = read_metadata(smk.input.views)  # build_dataset's crop and patch: the trial makes its inputs with them
crop, patch = json.loads(views_meta.get("crop", "null")), json.loads(views_meta.get("patch", "null"))
own = ~train.rows[MV.EXTRA].to_numpy(bool) if MV.EXTRA in train.rows else slice(None)  # one row per grasp
n_grasps, n_rows = len(train.rows[own]), len(train)  # grasps, and their (grasp, view) rows (evaluative.train_views)
MF.save_model(model, smk.output.weights, train_grasps=n_grasps, train_rows=n_rows, val_grasps=len(val), init=p["init"],
              standardise_grasp=p["standardise_grasp"], crop=crop, **({"patch": patch} if model_name == "eml" else {}),
              **({"network_seed": network_seed} if network_seed else {}))  # fmt: skip
stage.write_parquet(metrics, smk.output.table, model=model_name, spec=spec.to_dict(), train_grasps=n_grasps,
                    train_rows=n_rows, train_successes=int(train.label[own].sum()), val_grasps=len(val),
                    val_successes=int(val.label.sum()))  # fmt: skip
save_figure(SE.learning_curve_figure(metrics, f"{model_name} ({p['init']}, width {p['width']}, {p['image_size']} px)"),
            smk.output.figure)  # fmt: skip
val_pred = TRN.prediction_table(val, TRN.predict(model, val))  # the kept weights on the validation part
stage.log.info("%s on val: %d grasps, mean within-scene AUC %.3f", model_name, len(val_pred),
               mean_scene_auc(val_pred["scene_id"].to_numpy(), val_pred["label"].to_numpy(), val_pred["p_success"]))  # fmt: skip
stage.write_parquet(val_pred, smk.output.val_predictions, TRN.PREDICTION_SCHEMA, model=model_name, split="val")
Path(smk.params.checkpoint).unlink(missing_ok=True)  # done: a later run with other settings starts afresh
