"""Learnability through the real data path (thesis 5.3, 5.5): synthetic rollouts whose success follows a rule in
the grasp's camera frame go through the dataset's build (`dataset.build_split`) to Parquet, EM1's training and
saved weights, prediction from the file, and the simulated evaluation. GEA's top-ranked grasp must beat GM's
likelihood ranking (uninformative here) and the random source: only a dataset whose labels are the rollouts'
outcomes and whose grasp vectors are the waypoints in the view's camera frame lets the network learn the rule."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from pipeline.core import transforms as T
from pipeline.core.formats import read_parquet, write_parquet
from pipeline.grasping.evaluation import simulated as SE
from pipeline.grasping.evaluative import dataset as DS
from pipeline.grasping.evaluative import model_files as MF
from pipeline.grasping.evaluative import networks as EV
from pipeline.grasping.evaluative import training as TRN
from pipeline.sim import hand as H

pytestmark = pytest.mark.usefixtures("one_torch_thread")  # tests/conftest.py
PARAMS = {"image_size": 32, "val_fraction": 0.25, "balance": "weight", "score_view": "reference"}
N_VIEWS = 2


def camera(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A camera 0.5 m from the object on a random bearing above the table, looking at it (pipeline.sim.camera)."""
    az, el = rng.uniform(0, 2 * np.pi), rng.uniform(0.3, 1.2)
    eye = 0.5 * np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
    return eye, T.mat_to_quat(T.look_at(eye, np.zeros(3)))


def left_of_centre(p: np.ndarray, eye: np.ndarray, quat: np.ndarray) -> bool:
    """The rule: the wrist lies left of the image centre in the camera that scores it (camera-frame x < 0)."""
    return bool((T.quat_to_mat(quat).T @ (p - eye))[0] < 0)


def synthetic_rollouts(split: str, n_scenes: int, n_cand: int, seed: int) -> dict[str, pd.DataFrame]:
    """Scenes, views (noise images, view 0 the reference), GM candidates with an uninformative likelihood rank,
    their rollouts (success by the rule in the view the dataset puts the grasp in: the assigned view for training,
    the reference view for test) and, for test, a random source's candidates and rollouts on the same scenes."""
    rng = np.random.default_rng(seed)
    ids = [f"{split}-{i:03d}" for i in range(n_scenes)]
    scenes = pd.DataFrame({"scene_id": ids, "object_id": [f"can_{split}_{i % 3}" for i in range(n_scenes)],
                           "class_name": "can"})  # fmt: skip
    views, cands, rolls, rand_c, rand_r = [], [], [], [], []
    for s in ids:
        cams = [camera(rng) for _ in range(N_VIEWS)]
        for v, (eye, q) in enumerate(cams):
            image = rng.integers(0, 256, (32, 32, 3), dtype=np.uint8).tobytes()
            views.append({"scene_id": s, "view": v, "reference": v == 0, "eye": eye.tolist(), "quat": q.tolist(),
                          "image_size": 32, "image": image})  # fmt: skip
        for source, c_out, r_out in (("gm", cands, rolls), ("random", rand_c, rand_r)):
            if source == "random" and split != "test":
                continue
            rank = rng.permutation(n_cand)
            for c in range(n_cand):
                p = rng.uniform(-0.08, 0.08, 3)  # the wrist's approach point near the object, every waypoint
                quat = rng.normal(size=(DS.NWAYPOINTS, 4))
                quat /= np.linalg.norm(quat, axis=1, keepdims=True)
                ctrl = rng.uniform(-1, 1, (DS.NWAYPOINTS, 20))
                wp = np.concatenate([np.tile(p, (DS.NWAYPOINTS, 1)), quat, ctrl], axis=1)
                view = int(rng.integers(N_VIEWS))
                eye, q = cams[0 if split == "test" else view]
                ok = left_of_centre(p, eye, q)
                c_out.append({"scene_id": s, "candidate_id": c, "source": source, "grasp_type": "pinch",
                              "grasp_type_index": 2, "view": view, "waypoints": H.from_thesis_order(wp).reshape(-1).tolist(),
                              "rank": int(rank[c]) if source == "gm" else -1, "log_likelihood": -float(rank[c])})  # fmt: skip
                outcome = "success" if ok else "failure"
                r_out.append({"scene_id": s, "candidate_id": c, "outcome": outcome, "success": ok, "counted": True,
                              "table_collision": False, "start_contact": False})  # fmt: skip
    catalog = pd.DataFrame({"object_id": [f"can_{split}_{k}" for k in range(3)], "split": split})
    out = dict(scenes=scenes, views=pd.DataFrame(views), candidates=pd.DataFrame(cands),
               rollouts=pd.DataFrame(rolls), catalog=catalog)  # fmt: skip
    if split == "test":
        out["random"] = (pd.DataFrame(rand_r), pd.DataFrame(rand_c))
    return out


def build(split: str, data: dict, tmp_path) -> tuple[str, str]:
    """build_dataset[split]: the split's grasps and views written to and read back from Parquet."""
    b = DS.build_split(split, data["scenes"], data["views"], data["candidates"], data["rollouts"], data["catalog"],
                       PARAMS, np.random.default_rng(0))  # fmt: skip
    grasps, views = tmp_path / f"{split}.parquet", tmp_path / f"{split}_views.parquet"
    write_parquet(b.grasps, grasps, DS.DATASET_SCHEMA)
    write_parquet(b.views, views, DS.DATASET_VIEW_SCHEMA)
    return str(grasps), str(views)


def top_grasp_rates(tmp_path, seed: int = 0) -> dict[str, float]:
    """The whole path: build, train EM1 and save it, predict from the file, evaluate; top-grasp rate per method."""
    train_set = synthetic_rollouts("train", 32, 12, seed=100 + seed)
    test_set = synthetic_rollouts("test", 24, 10, seed=200 + seed)
    tr_g, tr_v = build("train", train_set, tmp_path)
    te_g, te_v = build("test", test_set, tmp_path)
    train = DS.load_grasp_data(tr_g, tr_v, "train")
    val = DS.load_grasp_data(tr_g, tr_v, "val")
    model = EV.build_model(EV.ModelSpec("em1", width=0.125, image_size=32, init="scratch"), seed=seed)
    config = TRN.TrainConfig(epochs=8, batch_size=32, lr=3e-3, patience=0, seed=seed, standardise_grasp=True)
    TRN.train(model, train, val, config)
    weights = MF.save_model(model, tmp_path / "em1.pt")
    test = DS.load_grasp_data(te_g, te_v)
    p = TRN.predict(str(weights), test)  # predict[em1, test]: the network rebuilt from its file
    pred = pd.DataFrame({"scene_id": test.rows["scene_id"], "candidate_id": test.rows["candidate_id"], "p_success": p})
    write_parquet(pred, tmp_path / "pred.parquet")
    tables = SE.evaluate(read_parquet(te_g).drop(columns=["grasp"]), {"em1": read_parquet(tmp_path / "pred.parquet")},
                         test_set["random"])  # fmt: skip
    top = tables["top_grasp"].set_index("method")
    assert (top["top_scenes"] == 24).all(), top
    return top["top_rate"].to_dict()


# Measured (seeds 0-2): GEA1 1.0 on each; GM 0.71, 0.46, 0.58 and random 0.67, 0.54, 0.54 (the rule's base rate,
# about one half). Shuffled training labels give GEA1 0.58-0.79, zeroed grasp vectors GM's own order (ties), the
# world frame in place of the camera's 0.33-0.5: each fails the bound on every seed.
def test_gea_top_grasp_beats_gm_and_random_through_dataset_training_and_evaluation(tmp_path):
    rates = top_grasp_rates(tmp_path)
    assert rates["gea1"] >= 0.9, rates
    assert rates["gea1"] >= max(rates["gm"], rates["random"]) + 0.2, rates
