"""Multi-view training pairs (multiview.pair_views): the extra rows' grasp vectors, weights, views, determinism."""

import numpy as np
import pandas as pd
import pytest

from pipeline.config import validate_config
from pipeline.core import transforms as T
from pipeline.core.config import ConfigError
from pipeline.core.formats import read_metadata, read_parquet, write_parquet
from pipeline.grasping.evaluative import dataset as DS
from pipeline.grasping.evaluative import multiview as MV
from pipeline.sim import hand as H
from tests.grasping.evaluative.test_dataset import synthetic_split
from tests.helpers.train_script import run_train_script

NVIEWS = 5


def _quat(rng, n):
    q = rng.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def _tables(seed=0, scenes=("a", "b"), per_scene=4):
    """Synthetic DATASET_SCHEMA rows (train and val), their candidates and NVIEWS cameras per scene."""
    rng = np.random.default_rng(seed)
    cams = pd.DataFrame([{"scene_id": s, "view": v, "eye": rng.normal(size=3), "quat": _quat(rng, 1)[0]}
                         for s in scenes for v in range(NVIEWS)])  # fmt: skip
    cands, rows = [], []
    for i, s in enumerate(scenes):
        for c in range(per_scene):
            pos, quat, ctrl = rng.normal(size=(10, 3)), _quat(rng, 10), rng.normal(size=(10, 20))
            cands.append({"scene_id": s, "candidate_id": c, "waypoints": H.waypoint(pos, quat, ctrl).ravel()})
            rows.append({"scene_id": s, "candidate_id": c, "part": "val" if i == len(scenes) - 1 else "train",
                         "view": int(rng.integers(NVIEWS)), "grasp_type_index": c % 10, "label": c % 2,
                         "weight": np.float32(0.5 + c), "grasp": np.zeros(DS.GRASP_DIM, np.float32),
                         "patch": b"p"})  # fmt: skip
    return pd.DataFrame(rows), pd.DataFrame(cands), cams


def test_extra_rows_are_the_candidate_in_the_other_views_camera_frame():
    grasps, cands, cams = _tables()
    out = MV.pair_views(grasps, cands, cams, 3, np.random.default_rng(0))
    extra = out[out[MV.EXTRA]]
    assert len(extra) == 2 * (grasps["part"] == "train").sum()
    for r in extra.itertuples():
        cam = cams[(cams["scene_id"] == r.scene_id) & (cams["view"] == r.view)].iloc[0]
        w = cands[(cands["scene_id"] == r.scene_id) & (cands["candidate_id"] == r.candidate_id)].iloc[0]
        want = DS.to_camera_frame(H.to_thesis_order(w["waypoints"].reshape(10, 27)), cam["eye"], cam["quat"])
        np.testing.assert_allclose(r.grasp[:270].reshape(10, 27), want, atol=1e-5)
        np.testing.assert_array_equal(r.grasp[270:], np.eye(10)[r.grasp_type_index])
        # the known answer: the wrist position is R^T (p - eye) of that camera
        p = H.to_thesis_order(w["waypoints"].reshape(10, 27))[0, :3]
        np.testing.assert_allclose(r.grasp[:3], T.quat_to_mat(cam["quat"]).T @ (p - cam["eye"]), atol=1e-5)
    assert extra["patch"].isna().all()  # EM-L keeps its one-view rows


def test_weights_per_grasp_unchanged_views_distinct_val_untouched():
    grasps, cands, cams = _tables()
    out = MV.pair_views(grasps, cands, cams, 4, np.random.default_rng(1))
    key = ["scene_id", "candidate_id"]
    before = grasps.set_index(key)["weight"]
    after = out.groupby(key)["weight"].sum()
    np.testing.assert_allclose(after.loc[before.index], before, rtol=1e-6)
    per = out.groupby(key)["view"].agg(["size", "nunique"])
    assert (per["size"] == per["nunique"]).all()  # no view twice for one grasp
    train = out[out["part"] == "train"].groupby(key).size()
    assert (train == 4).all()
    val = out[out["part"] == "val"]
    pd.testing.assert_frame_equal(val.drop(columns=MV.EXTRA).reset_index(drop=True),
                                  grasps[grasps["part"] == "val"].reset_index(drop=True))  # fmt: skip
    assert (out.groupby(key)["label"].nunique() == 1).all()


def test_all_other_views_when_k_exceeds_them():
    grasps, cands, cams = _tables()
    out = MV.pair_views(grasps, cands, cams, NVIEWS + 3, np.random.default_rng(2))
    train = out[out["part"] == "train"].groupby(["scene_id", "candidate_id"])["view"].nunique()
    assert (train == NVIEWS).all()


def test_deterministic_for_a_seed_and_k1_is_todays_table():
    grasps, cands, cams = _tables()
    a = MV.pair_views(grasps, cands, cams, 3, np.random.default_rng(5))
    b = MV.pair_views(grasps, cands, cams, 3, np.random.default_rng(5))
    pd.testing.assert_frame_equal(a, b)
    c = MV.pair_views(grasps, cands, cams, 3, np.random.default_rng(6))
    assert not a["view"].equals(c["view"])
    one = MV.pair_views(grasps, cands, cams, 1, np.random.default_rng(5))
    pd.testing.assert_frame_equal(one.drop(columns=MV.EXTRA), grasps)
    assert not one[MV.EXTRA].any()
    with pytest.raises(ValueError, match="train_views"):
        MV.pair_views(grasps, cands, cams, 0, np.random.default_rng(5))


def test_own_views_gives_back_todays_table_and_object_crop_is_refused():
    grasps, cands, cams = _tables()
    out = MV.pair_views(grasps, cands, cams, 4, np.random.default_rng(3))
    assert MV.schema_of(out) == MV.PAIRED_SCHEMA and MV.schema_of(grasps) == DS.DATASET_SCHEMA
    pd.testing.assert_frame_equal(MV.own_views(out), grasps, check_exact=False, rtol=1e-6)
    with pytest.raises(ValueError, match="centre crop"):
        MV.pair_views(grasps, cands, cams, 2, np.random.default_rng(3), crop_mode="object")


def test_bad_train_views_names_the_key():
    for value in (0, 1.5):
        with pytest.raises(ConfigError, match=r"evaluative[.]train_views:"):
            validate_config({"evaluative": {"train_views": value}})
    assert validate_config({})["evaluative"]["train_views"] == 1  # the thesis's one view per grasp


def test_train_script_reads_the_pairs_and_counts_grasps_not_rows(tmp_path):
    scenes, views, cands, rolls, catalog = synthetic_split("train", n_scenes=6, n_cand=6, size=32)
    params = {"image_size": 32, "val_fraction": 0.34, "balance": "weight", "score_view": "assigned"}
    b = DS.build_split("train", scenes, views, cands, rolls, catalog, params, np.random.default_rng(0))
    g = MV.pair_views(b.grasps, cands, views[views["view"] >= 0], 3, np.random.default_rng(0))
    gp, vp = tmp_path / "g.parquet", tmp_path / "v.parquet"
    write_parquet(g, gp, MV.schema_of(g))
    write_parquet(b.views, vp, DS.DATASET_VIEW_SCHEMA)
    out = run_train_script(tmp_path, gp, vp, width=0.0625, epochs=1, patience=0)
    meta = read_metadata(out["table"])
    own = b.grasps[b.grasps["part"] == "train"]
    assert int(meta["train_grasps"]) == len(own) and int(meta["train_rows"]) == 3 * len(own) > 0
    assert int(meta["train_successes"]) == int(own["label"].sum())
    assert len(read_parquet(out["val_predictions"])) == (b.grasps["part"] == "val").sum()  # val: one row per grasp
