"""predict[model, split]: the trained network's success probability of every grasp of a dataset split."""

import pandas as pd
import pyarrow as pa
import torch

from pipeline.core.stage import Stage
from pipeline.grasping.evaluative import dataset as DS
from pipeline.grasping.evaluative import local_net as LN
from pipeline.grasping.evaluative import model_files as MF
from pipeline.grasping.evaluative import preprocessing as PP
from pipeline.grasping.evaluative import training as TRN

smk = snakemake  # noqa: F821 (injected by Snakemake)
model_name, split = smk.wildcards.model, smk.wildcards.split
stage = Stage(smk, "predict", model_name, split)
torch.set_num_threads(int(smk.params.evaluative["threads"]))
data = DS.load_grasp_data(smk.input.grasps, smk.input.views)
data = LN.patch_data(data) if model_name == "eml" else data  # EM-L: each grasp's patch is its view
p = TRN.predict(MF.load_model(smk.input.weights, PP.select_device()), data)
out = pd.DataFrame({"scene_id": data.rows["scene_id"], "candidate_id": data.rows["candidate_id"], "p_success": p})
schema = pa.schema([("scene_id", pa.string()), ("candidate_id", pa.int32()), ("p_success", pa.float64())])
stage.log.info("%s on %s: %d grasps, mean p_success %.3f", model_name, split, len(out), out.p_success.mean())
stage.write_parquet(out, smk.output.table, schema, model=model_name, split=split)
