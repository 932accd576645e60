"""The evaluative dataset (pipeline.grasping.evaluative.dataset; thesis 5.3, 5.3.3, 5.5): the grasp vector in the camera frame,
the one-hot type, exclusions, balancing, the validation split by scene, the test objects check, views once."""

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.core import transforms as T
from pipeline.core.formats import write_parquet
from pipeline.grasping.evaluative import dataset as DS
from pipeline.sim import hand as H


def _rand_quat(rng, n=None):
    q = rng.normal(size=(4,) if n is None else (n, 4))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(q[..., :1] < 0, -q, q)


def _waypoints(rng, n):
    """(n, 10, 27) thesis-order waypoints with random poses and targets."""
    pos = rng.normal(size=(n, DS.NWAYPOINTS, 3)) * 0.2
    quat = _rand_quat(rng, n * DS.NWAYPOINTS).reshape(n, DS.NWAYPOINTS, 4)
    ctrl = rng.uniform(-1, 1, size=(n, DS.NWAYPOINTS, 20))
    return np.concatenate([pos, quat, ctrl], axis=-1)


def test_waypoint_at_the_eye_maps_to_the_origin_and_targets_are_unchanged():
    rng = np.random.default_rng(0)
    eye, cq = np.array([0.3, -0.2, 0.5]), _rand_quat(rng)
    w = np.concatenate([eye, [1, 0, 0, 0], np.arange(20.0)])
    c = DS.to_camera_frame(w, eye, cq)
    np.testing.assert_allclose(c[:3], 0, atol=1e-12)
    np.testing.assert_array_equal(c[7:], np.arange(20.0))
    # the wrist's identity orientation seen from the camera is the camera's inverse rotation
    np.testing.assert_allclose(T.quat_to_mat(c[3:7]), T.quat_to_mat(cq).T, atol=1e-12)


def test_a_point_the_camera_looks_at_is_on_its_minus_z_axis():
    eye, target = np.array([0.4, 0.1, 0.35]), np.array([0.02, -0.03, 0.0])
    cq = T.mat_to_quat(T.look_at(eye, target))  # pipeline.sim.camera's convention: looks along -z, y up
    w = np.concatenate([target, [1, 0, 0, 0], np.zeros(20)])
    c = DS.to_camera_frame(w, eye, cq)
    np.testing.assert_allclose(c[:3], [0, 0, -np.linalg.norm(target - eye)], atol=1e-12)


def test_rotating_the_camera_rotates_the_grasp_the_other_way():
    rng = np.random.default_rng(1)
    w = _waypoints(rng, 1)[0]
    eye = np.zeros(3)
    turn = T.axis_angle_mat(np.array([0, 0, 1.0]), np.array(0.7))  # camera turned 0.7 rad about world z
    c0 = DS.to_camera_frame(w, eye, np.array([1.0, 0, 0, 0]))
    c1 = DS.to_camera_frame(w, eye, T.mat_to_quat(turn))
    np.testing.assert_allclose(c1[:, :3], c0[:, :3] @ turn, atol=1e-12)  # = turn.T @ p
    np.testing.assert_allclose(T.quat_to_mat(c1[:, 3:7]), turn.T @ T.quat_to_mat(c0[:, 3:7]), atol=1e-12)
    assert (c1[:, 3] >= 0).all()


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**31))
def test_camera_frame_round_trip(seed):
    rng = np.random.default_rng(seed)
    w = _waypoints(rng, 3)
    eye, cq = rng.normal(size=(3, 1, 3)), _rand_quat(rng, 3)[:, None]
    back = DS.to_world_frame(DS.to_camera_frame(w, eye, cq), eye, cq)
    np.testing.assert_allclose(back, w, atol=1e-10)


def test_grasp_vector_layout_thesis_order_then_one_hot():
    rng = np.random.default_rng(2)
    pos, quat, ctrl = rng.normal(size=(10, 3)), _rand_quat(rng, 10), rng.normal(size=(10, 20))
    mj = H.waypoint(pos, quat, ctrl).reshape(1, -1)  # MuJoCo control order, as candidates store it
    v = DS.grasp_vectors(mj, np.zeros((1, 3)), np.array([[1.0, 0, 0, 0]]), np.array([3]))
    assert v.shape == (1, DS.GRASP_DIM) == (1, 280) and v.dtype == np.float32
    way = v[0, :270].reshape(10, 27)
    np.testing.assert_allclose(way[:, :3], pos, atol=1e-6)
    np.testing.assert_allclose(np.abs((way[:, 3:7] * quat).sum(1)), 1, atol=1e-6)  # same rotation, sign w >= 0
    np.testing.assert_allclose(way[:, 7:], ctrl, atol=1e-6)
    np.testing.assert_array_equal(v[0, 270:], np.eye(10)[3])


def test_one_hot_and_type_lookup():
    np.testing.assert_array_equal(
        DS.one_hot(np.array([0, 9, -1, 10])), np.vstack([np.eye(10)[[0, 9]], np.zeros((2, 10))])
    )
    by_name = pd.DataFrame({"grasp_type": ["pinch", "power", "rim"]})
    np.testing.assert_array_equal(DS.grasp_type_indices(by_name), [2, -1, 7])  # `power` is none of the ten
    by_index = pd.DataFrame({"grasp_type": ["x", "y"], "grasp_type_index": [4, 0]})
    np.testing.assert_array_equal(DS.grasp_type_indices(by_index), [4, 0])


def _rollouts(outcomes, table, start):
    return pd.DataFrame({
        "outcome": outcomes,
        "table_collision": table,
        "start_contact": start,
        "counted": [not (t or s or o == "unstable") for o, t, s in zip(outcomes, table, start, strict=True)],
    })  # fmt: skip


def test_exclusions_are_counted_by_first_reason():
    r = _rollouts(["success", "failure", "dropped", "unstable", "dropped", "failure"],
                  [False, True, True, False, False, False], [False, True, False, False, False, True])  # fmt: skip
    flags = DS.exclusion_flags(r)
    np.testing.assert_array_equal(flags["keep"], [True, False, False, False, False, False])
    c = DS.exclusion_counts(flags)
    assert (c["executed"], c["kept"], c["excluded"]) == (6, 1, 5)
    assert (c["excluded_table_collision"], c["excluded_start_contact"]) == (2, 1)
    assert (c["excluded_unstable"], c["excluded_dropped"], c["not_counted_other"]) == (1, 1, 0)
    assert (c["flag_table_collision"], c["flag_start_contact"], c["flag_dropped"]) == (2, 2, 2)


def test_balance_by_weight_keeps_all_and_equalises_the_classes():
    label = np.array([1] * 3 + [0] * 27)
    keep, w = DS.balance(label, "weight", np.random.default_rng(0))
    assert keep.all()
    assert w[label == 1].sum() == pytest.approx(w[label == 0].sum()) == pytest.approx(15)
    assert w.mean() == pytest.approx(1.0)


def test_balance_by_subsampling_is_seeded_and_equal():
    label = np.array([1] * 4 + [0] * 20)
    k1, w1 = DS.balance(label, "subsample", np.random.default_rng(5))
    k2, _ = DS.balance(label, "subsample", np.random.default_rng(5))
    np.testing.assert_array_equal(k1, k2)
    assert (label[k1] == 1).sum() == (label[k1] == 0).sum() == 4 and (w1 == 1).all()
    keep, w = DS.balance(np.zeros(5, int), "weight", np.random.default_rng(0))  # one class: nothing to balance
    assert keep.all() and (w == 1).all()


@settings(max_examples=30, deadline=None)
@given(n=st.integers(1, 40), frac=st.floats(0, 0.5), seed=st.integers(0, 1000))
def test_validation_scenes_are_a_seeded_share_of_scenes(n, frac, seed):
    scenes = [f"s{i}" for i in range(n)] * 3
    val = DS.validation_scenes(scenes, frac, np.random.default_rng(seed))
    assert val == DS.validation_scenes(scenes, frac, np.random.default_rng(seed))
    assert val <= set(scenes)
    # the exact share: round(frac * n) distinct scenes, at least one and never all when there are two or more
    expected = 0 if frac <= 0 or n < 2 else min(n - 1, max(1, round(frac * n)))
    assert len(val) == expected
    # the draw is the seed's: another seed picks another subset somewhere in a few tries
    if 0 < expected < n - 1:
        others = {frozenset(DS.validation_scenes(scenes, frac, np.random.default_rng(seed + k))) for k in range(1, 8)}
        assert len(others | {frozenset(val)}) > 1


# ---------------------------------------------------------------- a synthetic split, end to end
def synthetic_split(split="train", n_scenes=8, n_cand=6, n_views=4, size=16, seed=0):
    rng = np.random.default_rng(seed)
    scenes = pd.DataFrame({"scene_id": [f"{split}-{i:03d}" for i in range(n_scenes)],
                           "object_id": [f"can_{split}_{i % 2}" for i in range(n_scenes)], "class_name": "can"})  # fmt: skip
    views = pd.DataFrame([
        {"scene_id": s, "view": v, "eye": rng.normal(size=3).tolist(), "quat": _rand_quat(rng).tolist(),
         "image_size": size, "image": np.full((size, size, 3), 10 * i + v, np.uint8).tobytes()}
        for i, s in enumerate(scenes.scene_id) for v in range(n_views)
    ])  # fmt: skip
    cands, rolls = [], []
    for s in scenes.scene_id:
        for c in range(n_cand):
            w = H.from_thesis_order(_waypoints(rng, 1)[0]).reshape(-1)
            cands.append({"scene_id": s, "candidate_id": c, "source": "gm", "grasp_type": "pinch",
                          "view": int(rng.integers(n_views)), "waypoints": w.tolist(), "log_likelihood": -float(c),
                          "grasp_type_index": int(rng.integers(10)), "rank": c})  # fmt: skip
            table = bool(rng.random() < 0.2)
            outcome = "success" if rng.random() < 0.3 else "failure"
            rolls.append({"scene_id": s, "candidate_id": c, "outcome": outcome, "success": outcome == "success",
                          "counted": not table, "table_collision": table, "start_contact": False})  # fmt: skip
    catalog = pd.DataFrame({"object_id": [f"can_{split}_0", f"can_{split}_1"], "split": split})
    return scenes, views, pd.DataFrame(cands), pd.DataFrame(rolls), catalog


PARAMS = {"image_size": 8, "val_fraction": 0.25, "balance": "weight", "score_view": "assigned"}


def assert_vectors_in_row_views(rows: pd.DataFrame, views: pd.DataFrame) -> None:
    """Each dataset row's grasp vector (first 270 numbers) is its candidate's waypoints in the frame of the row's view."""
    cams = views.set_index(["scene_id", "view"])
    for row in rows.itertuples():
        cam = cams.loc[(row.scene_id, row.view)]
        wt = H.to_thesis_order(np.asarray(row.waypoints).reshape(10, 27))
        expect = DS.to_camera_frame(wt, np.asarray(cam.eye), np.asarray(cam.quat)).reshape(-1)
        np.testing.assert_allclose(np.asarray(row.grasp)[:270], expect, atol=1e-5)


def test_build_split_parts_by_scene_balance_and_vectors():
    scenes, views, cands, rolls, catalog = synthetic_split()
    b = DS.build_split("train", scenes, views, cands, rolls, catalog, PARAMS, np.random.default_rng(0))
    g = b.grasps
    assert len(g) == b.counts["kept"] == int(rolls["counted"].sum())
    assert g.groupby("scene_id")["part"].nunique().max() == 1  # no scene on both sides
    assert set(g["part"]) == {"train", "val"} and g.loc[g.part == "val", "scene_id"].nunique() == 2
    for p in ("train", "val"):
        s = g[g.part == p]
        assert s.weight[s.label == 1].sum() == pytest.approx(s.weight[s.label == 0].sum(), rel=1e-5)
    # every kept row, joined to its rollout and candidate on (scene, candidate): its label is the rollout's outcome,
    # its grasp vector the candidate's waypoints in the frame of the row's view, then its type one-hot
    key = ["scene_id", "candidate_id"]
    j = g.merge(rolls, on=key, validate="one_to_one", suffixes=("", "_roll"))
    j = j.merge(cands, on=key, validate="one_to_one", suffixes=("", "_cand"))
    assert len(j) == len(g) and (j["view"] == j["view_cand"]).all()
    np.testing.assert_array_equal(j["label"].to_numpy(), (j["outcome_roll"] == "success").to_numpy().astype(int))
    kept = set(zip(g.scene_id, g.candidate_id))
    assert kept == set(zip(*rolls.loc[rolls.counted, key].T.to_numpy()))  # excluded: exactly the uncounted
    assert_vectors_in_row_views(j, views)
    for row in j.itertuples():
        onehot = np.asarray(row.grasp)[270:280]
        assert onehot[row.grasp_type_index_cand] == 1 and onehot.sum() == 1
    assert len(b.views) == len(views) and (b.views.image_size == 8).all()  # every view once, resized


def test_test_grasps_are_scored_in_their_scenes_reference_view():
    """score_view reference (5.6's protocol): every test grasp of a scene in its reference view, the grasp vector in
    that camera's frame; training grasps keep the views they were assigned."""
    for split in ("test", "train"):
        scenes, views, cands, rolls, catalog = synthetic_split(split)
        views["reference"] = views["view"] == (views.index // 4) % 4  # scene i's reference view: i mod 4
        b = DS.build_split(split, scenes, views, cands, rolls, catalog, {**PARAMS, "score_view": "reference"},
                           np.random.default_rng(0))  # fmt: skip
        j = b.grasps.merge(cands, on=["scene_id", "candidate_id"], suffixes=("", "_cand"))
        ref = views[views.reference].set_index("scene_id")["view"]
        if split == "train":
            assert (j["view"] == j["view_cand"]).all()
            continue
        assert (j["view"].to_numpy() == ref.loc[j["scene_id"]].to_numpy()).all()
        assert (j["view"] != j["view_cand"]).any()  # the assigned views were elsewhere
        assert_vectors_in_row_views(j, views)
    scenes, views, cands, rolls, catalog = synthetic_split("test")
    with pytest.raises(ValueError, match="no reference view"):
        DS.build_split("test", scenes, views.assign(reference=False), cands, rolls, catalog,
                       {**PARAMS, "score_view": "reference"}, np.random.default_rng(0))  # fmt: skip


def test_test_scenes_must_use_test_objects():
    scenes, views, cands, rolls, catalog = synthetic_split("test")
    catalog.loc[0, "split"] = "train"
    with pytest.raises(ValueError, match="outside the test objects"):
        DS.build_split("test", scenes, views, cands, rolls, catalog, PARAMS, np.random.default_rng(0))


def test_load_grasp_data_joins_views_once(tmp_path):
    scenes, views, cands, rolls, catalog = synthetic_split("test", size=8)
    b = DS.build_split("test", scenes, views, cands, rolls, catalog, PARAMS, np.random.default_rng(0))
    assert set(b.grasps["part"]) == {"test"} and (b.grasps["weight"] == 1).all()  # test: as collected
    gp, vp = tmp_path / "g.parquet", tmp_path / "v.parquet"
    write_parquet(b.grasps, gp, DS.DATASET_SCHEMA)
    write_parquet(b.views, vp, DS.DATASET_VIEW_SCHEMA)
    data = DS.load_grasp_data(str(gp), str(vp))
    assert len(data) == len(b.grasps) and len(data.images) <= len(views)
    # each grasp's image is its (scene, view)'s: the synthetic image value encodes both
    si = data.rows["scene_id"].map({s: i for i, s in enumerate(scenes.scene_id)}).to_numpy()
    np.testing.assert_array_equal(data.images[data.view_index, 0, 0, 0], 10 * si + data.rows["view"].to_numpy())
    every = DS.load_grasp_data(str(gp), str(vp), all_views=True)
    assert len(every.images) == len(views)
    only = DS.views_only(every, max_views=5, rng=np.random.default_rng(0))
    assert len(only.images) == 5 and len(only) == 0


def test_storage_per_grasp_at_the_thesis_scale():
    s = DS.storage_per_grasp(1_081_332, 20_025 * 20)
    assert s["image_bytes"] == 224 * 224 * 3 and s["vector_bytes"] == 1120
    assert s["per_grasp_views_once"] == pytest.approx(1120 + 150528 * 400500 / 1081332)
    assert s["per_grasp_image_each"] / s["per_grasp_views_once"] > 2.5
