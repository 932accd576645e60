"""The paired trial (thesis 5.6) on primitive objects, with the random source and a stub ranking (no GM, no
networks): feasibility, picking, shared execution, the MCAP scene, McNemar on the outcomes."""

import math

import numpy as np
import pandas as pd
import pytest
import yaml

from pipeline.config import validate_config
from pipeline.core import transforms as T
from pipeline.core.mcap import mcap_summary, read_mcap
from pipeline.core.seeds import rng_for
from pipeline.grasping.evaluation import feasibility as FEAS
from pipeline.grasping.evaluation import mcnemar as MC
from pipeline.grasping.evaluation import paired_outcomes as PO
from pipeline.grasping.evaluation import trial as TRIAL
from pipeline.grasping.evaluation import trial_methods as TM
from pipeline.reporting import thesis_values as TV
from pipeline.sim import candidates as K
from pipeline.sim import catalog as CAT
from pipeline.sim import hand as H
from pipeline.sim import rollout as R
from pipeline.sim import scenes as S
from pipeline.sim import stages as SS


@pytest.fixture(scope="module")
def cfg():
    return validate_config(yaml.safe_load(open(SS.__file__.replace("pipeline/sim/stages.py", "config.yaml"))))


def _candidate(pos, quat=(1.0, 0, 0, 0)):
    """A candidate whose 10 waypoints all hold the wrist at `pos` (open hand)."""
    w = np.tile(H.waypoint(np.asarray(pos, float), np.asarray(quat, float), H.OPEN), (K.NWAYPOINTS, 1))
    return {"waypoints": w.ravel(), "close_ctrl": H.CLOSED}


def _table(cands):
    return pd.DataFrame(
        {
            "scene_id": "s",
            "candidate_id": np.arange(len(cands), dtype=np.int32),
            "waypoints": [c["waypoints"] for c in cands],
            "close_ctrl": [c["close_ctrl"] for c in cands],
            "rank": np.arange(len(cands), dtype=np.int32),
            "log_likelihood": -np.arange(len(cands), dtype=float),
        }
    )


def test_feasibility_rejects_table_contact_and_out_of_reach():
    down = (0.0, 1.0, 0.0, 0.0)  # fingers pointing down: the hand reaches about 0.5 m below its mount
    cands = _table([_candidate([0, 0, 0.6], down), _candidate([0, 0, 0.3], down), _candidate([0.9, 0, 0.6], down)])
    f = FEAS.feasible(cands)
    assert f["feasible"].tolist() == [True, False, False]
    assert f["table_margin_m"][0] > 0.05 > f["table_margin_m"][1]  # 30 cm up, the fingers are in the table
    assert f["in_workspace"].tolist() == [True, True, False]
    # a candidate whose approach passes through the table, though its end is high, is caught along the way
    c = _candidate([0, 0, 0.6], down)
    w = c["waypoints"].reshape(K.NWAYPOINTS, -1).copy()
    w[4, H.POS] = [0, 0, 0.2]
    f2 = FEAS.feasible(_table([{**c, "waypoints": w.ravel()}]))
    assert not f2["feasible"][0]


def test_pick_takes_each_methods_top_feasible_and_gm_order():
    cands = _table([_candidate([0, 0, 0.3 + 0.01 * i]) for i in range(5)])
    ok = np.array([False, True, True, True, False])
    stub = lambda c, v, rng: c["candidate_id"].to_numpy(float)  # noqa: E731  (prefers the last candidate)
    rngs = {m: np.random.default_rng(0) for m in ("gm", "stub")}
    picks = pd.DataFrame(TRIAL.pick(cands, {"scene_id": "s"}, ok, {"gm": TM.rank_gm, "stub": stub}, rngs))
    gm, st = picks.set_index("method").loc["gm"], picks.set_index("method").loc["stub"]
    assert gm["candidate_id"] == 1 and gm["method_rank"] == 1  # 0 was infeasible
    assert st["candidate_id"] == 3 and st["method_rank"] == 1 and st["gm_rank"] == 3
    none = TRIAL.pick(cands, {"scene_id": "s"}, np.zeros(5, bool), {"gm": TM.rank_gm}, rngs)
    assert none[0]["candidate_id"] == -1 and math.isnan(none[0]["score"])


def test_random_ranking_is_seeded_and_a_permutation():
    cands = _table([_candidate([0, 0, 0.3])] * 20)
    a = TM.rank_random(cands, {}, np.random.default_rng(3))
    b = TM.rank_random(cands, {}, np.random.default_rng(3))
    assert np.array_equal(a, b) and sorted(a) == list(range(20))


def test_trial_objects_split_or_list():
    cat = pd.DataFrame({"object_id": ["a", "b", "c"], "split": ["train", "test", "test"]})
    assert TRIAL.trial_objects(cat, "test")["object_id"].tolist() == ["b", "c"]
    assert TRIAL.trial_objects(cat, ["a"])["split"].tolist() == ["trial"]
    with pytest.raises(ValueError, match="not in the object catalogue"):
        TRIAL.trial_objects(cat, ["zz"])


def test_shard_end_to_end_with_two_rankings(tmp_path, cfg, monkeypatch):
    catalog = CAT.write_primitive_objects(tmp_path / "prims")
    sim = dict(cfg["sim"])
    trial = {
        **cfg["trial"],
        "scenes_per_shard": 2,
        "candidates_per_scene": 6,
        "executor": {"lift_s": 1.0, "hold_s": 1.0},
    }
    first = lambda c, v, rng: -c["candidate_id"].to_numpy(float)  # noqa: E731  (the lowest id first)
    last = lambda c, v, rng: c["candidate_id"].to_numpy(float)  # noqa: E731  (the highest id first)
    methods = {"random": TM.rank_random, "first": first, "last": last, "copy": first}
    rng = lambda *s: rng_for(7, "paired_trial", 0, *s)  # noqa: E731
    out = TRIAL.run_shard(catalog, sim, trial, 0, rng, methods=methods, mcap_path=tmp_path / "t.mcap")
    o, scenes, views, cands = out["outcomes"], out["scenes"], out["views"], out["candidates"]
    assert len(scenes) == 2 and (views["view"] == -1).all() and views["reference"].all()
    assert scenes["scene_id"].str.startswith("trial-").all() and set(scenes["object_id"]) <= set(
        catalog.loc[catalog["split"] == "test", "object_id"]
    )
    assert np.allclose([a[0] for a in scenes["cam_azimuth"]], sim["robot_camera"]["azimuth"])
    assert len(o) == 2 * 4 and set(o.columns) == set(TRIAL.TRIAL_OUTCOME_SCHEMA.names)
    by = {m: o[o.method == m].set_index("scene_id") for m in methods}
    # each method's pick is its own ranking's best feasible candidate
    for sid in scenes["scene_id"]:
        ok = cands[(cands.scene_id == sid) & cands.feasible]["candidate_id"]
        assert len(ok), "the test needs feasible candidates in every scene"
        assert by["first"].loc[sid, "candidate_id"] == ok.min() and by["last"].loc[sid, "candidate_id"] == ok.max()
    # identical rankings pick the same grasp, which runs once: both get its outcome, both marked shared
    assert (by["first"]["candidate_id"] == by["copy"]["candidate_id"]).all() and by["copy"]["shared"].all()
    executed = o[o.candidate_id >= 0][["scene_id", "candidate_id"]].drop_duplicates()
    assert len(executed) >= 3  # first and last differ in both scenes
    # every recorded outcome is what an independent execution of the pick gives
    tsim = TRIAL.trial_sim(sim, trial)
    timing = R.Timing.from_config(tsim["executor"])
    with R.Executor(1, int(tsim["executor"]["chunk"])) as ex:
        for _, row in scenes.iterrows():
            mine = executed[executed.scene_id == row.scene_id]
            sub = cands[(cands.scene_id == row.scene_id) & cands.candidate_id.isin(mine.candidate_id)]
            scene = S.build_scene(row.to_dict(), CAT.object_source(row), physics=CAT.physics_kwargs(tsim),
                                  hand_settings=H.HandSettings.from_config(tsim["physics"]))  # fmt: skip
            again = ex.run(scene, *K.unpack(sub.sort_values("candidate_id")), timing,
                           **R.exit_settings(tsim["executor"])).outcomes  # fmt: skip
            again["candidate_id"] = np.sort(sub["candidate_id"].to_numpy())
            for _, a in again.iterrows():
                got = o[(o.scene_id == row.scene_id) & (o.candidate_id == a.candidate_id)]
                assert (got["outcome"] == a["outcome"]).all() and (got["success"] == bool(a["success"])).all()
                np.testing.assert_array_equal(got["lift_gain_m"], a["lift_gain_m"])  # the very same rollout
                np.testing.assert_array_equal(got["hold_slip_m"], a["hold_slip_m"])
    # the scene in the MCAP: entities, hand links, the reference cloud and depth image
    topics = mcap_summary(tmp_path / "t.mcap")
    assert topics["/scene"] == topics["/grasp"] == len(executed)
    assert {"/hand_tf", "/reference/cloud", "/reference/depth", "/reference/image", "/tf"} <= set(topics)
    scene = next(m for t, _, m in read_mcap(tmp_path / "t.mcap", ["/scene"]))
    ids = {e["id"] for e in scene["entities"]}
    assert {"table", "object"} <= ids and any(i.startswith("hand/") for i in ids)
    # the paired table McNemar reads: every scene valid here
    wide = PO.paired(o)
    assert set(wide.columns) == set(methods) and len(wide) == 2
    res = MC.compare(wide, [("first", "copy")], TV.TABLE_5_5_EFFECT)
    assert res.iloc[0]["first_only"] == res.iloc[0]["second_only"] == 0 and res.iloc[0]["p_chi2_cc"] == 1.0

    # a simulator blow-up in the first scene takes that scene out of the McNemar table; a method with no feasible
    # candidate (`none`) executes nothing and fails
    blown = scenes["scene_id"].iloc[0]
    run = R.Executor.run

    def blow_up_first_scene(self, scene, *a, **kw):
        res = run(self, scene, *a, **kw)
        if blow_up_first_scene.calls == 0:
            res.outcomes["outcome"], res.outcomes["success"] = "unstable", False
        blow_up_first_scene.calls += 1
        return res

    blow_up_first_scene.calls = 0
    monkeypatch.setattr(R.Executor, "run", blow_up_first_scene)
    picks = o[TRIAL.PICK_SCHEMA.names].copy()
    picks.loc[(picks.scene_id != blown) & (picks.method == "last"), ["candidate_id", "method_rank"]] = -1
    again = TRIAL.execute(scenes, cands, picks, tsim)
    assert not again.loc[again.scene_id == blown, "valid"].any() and again.loc[again.scene_id != blown, "valid"].all()
    assert list(PO.paired(again).index) == [s for s in scenes["scene_id"] if s != blown]
    none = again[(again.scene_id != blown) & (again.method == "last")].iloc[0]
    assert none["outcome"] == "none" and not none["success"] and not PO.paired(again)["last"].any()


def test_disagreements_order_and_figure(tmp_path):
    o = pd.DataFrame(
        {
            "scene_id": ["a", "a", "b", "b", "c", "c"],
            "method": ["gm", "gea1"] * 3,
            "success": [False, True, True, False, True, True],
            "valid": True,
        }
    )
    d = PO.disagreements(o, "gea1", "gm")
    assert d.index.tolist() == ["a", "b"] and d["first_wins"].tolist() == [True, False]
    assert PO.disagreements(o, "gea2", "gm").empty


def test_network_ranker_scores_every_candidate(tmp_path):
    """gea1 through the evaluative package's API: a small EM1 saved and loaded (weights_only), scores in [0, 1]."""
    from pipeline.grasping.evaluative import model_files as MF
    from pipeline.grasping.evaluative import networks as EV

    net = EV.network(EV.ModelSpec(name="em1", width=0.0625, image_size=32, init="scratch"))
    path = MF.save_model(net, tmp_path / "em1.pt")
    ranker = TM.network_rankers({"gea1": path})["gea1"]
    cands = _table([_candidate([0, 0, 0.3 + 0.01 * i]) for i in range(4)]).assign(grasp_type_index=[0, 1, 2, 3])
    img = np.random.default_rng(0).integers(0, 255, (64, 64, 3), dtype=np.uint8)
    view = {"scene_id": "s", "eye": [0.5, 0.0, 0.5], "quat": [1.0, 0, 0, 0], "image_size": 64, "image": img.tobytes()}
    scores = ranker(cands, view, np.random.default_rng(0))
    assert scores.shape == (4,) and ((scores >= 0) & (scores <= 1)).all()
    data = TM.trial_data(cands, view, 32)
    assert data.images.shape == (1, 32, 32, 3) and data.grasp.shape == (4, 280) and (data.view_index == 0).all()
    assert np.allclose(data.grasp[:, 270:].argmax(1), [0, 1, 2, 3])


def test_feasibility_defaults_are_the_schema_defaults(cfg):
    assert FEAS.Feasibility.from_config(cfg["trial"]["feasibility"]) == FEAS.Feasibility()
    assert FEAS.Feasibility.from_config({}) == FEAS.Feasibility()


def test_scene_mcap_entities_cloud_and_images(tmp_path, cfg):
    import base64

    from pipeline.core.mcap import McapLog
    from pipeline.sim import scene_mcap as SM
    from pipeline.sim import scenes as S

    catalog = CAT.write_primitive_objects(tmp_path / "prims")
    row = SS.sample_scenes(catalog, {**cfg["sim"], "scenes_per_shard": 1}, "test", 0, np.random.default_rng(0)).iloc[0]
    row = row.to_dict()
    scene = S.build_scene(row, CAT.object_source(row))
    msg = SM.scene_update(scene, 0)
    ents = {e["id"]: e for e in msg["entities"]}
    assert ents["table"]["cubes"][0]["size"] == {"x": 1.0, "y": 1.0, "z": 0.05}
    assert ents["object"]["frame_id"] == "object" and ents["object"]["frame_locked"]
    hand = [e for i, e in ents.items() if i.startswith("hand/")]
    assert len(hand) > 10 and all(e["frame_id"] == e["id"] for e in hand)
    frames = SM.HandFrames(scene).message(scene.model.qpos0, 0)
    assert {t["child_frame_id"] for t in frames["transforms"]} == {e["id"] for e in hand}
    pts = np.arange(12, dtype=np.float32).reshape(4, 3)
    pc = SM.point_cloud(pts, 0)
    assert np.array_equal(np.frombuffer(base64.b64decode(pc["data"]), np.float32).reshape(4, 3), pts)
    depth = SM.raw_image(np.full((2, 3), 0.5), 0)
    assert depth["encoding"] == "16UC1" and np.frombuffer(base64.b64decode(depth["data"]), "<u2").tolist() == [500] * 6
    with McapLog(tmp_path / "s.mcap") as log:  # a row-only writer (the demonstrations'): table, object, hand
        fk = H.HandFK()
        SM.log_row_scene(log, row, 0, fk.model, fk.geom_ids)
    ((_, _, m),) = read_mcap(tmp_path / "s.mcap", ["/scene"])
    assert {"table", "object"} <= {e["id"] for e in m["entities"]} and len(m["entities"]) > 10


OBJECT_CROP = {"mode": "object", "size_m": 0.2, "render_crop": 96, "depth_range": [0.3, 1.2]}
PATCH = {"size_m": 0.3, "size": 32, "render_crop": 96}  # EM-L's grasp-centred patch


@pytest.mark.parametrize(
    "crop,patch", [(None, None), (OBJECT_CROP, None), (None, PATCH)], ids=["centre", "object", "patch"]
)
def test_trial_network_inputs_equal_the_datasets_for_the_same_candidate_and_view(tmp_path, crop, patch):
    """A candidate scored by the trial (`trial_data`, in its reference view, with the model file's crop) and the same
    candidate as a dataset row associated with that view (`build_split`, written and read back as prediction reads
    it) give the network identical inputs: image and grasp vector, for the middle crop and the object crop, and
    EM-L's grasp-centred patch (each candidate's own, not all one)."""
    from pipeline.core.formats import write_parquet
    from pipeline.grasping.evaluative import dataset as DS

    rng = np.random.default_rng(4)
    n, size = 5, 48
    quat = T.yaw_quat(0.4) * np.array([1, 0.2, -0.1, 0.3])
    img = np.zeros((size, size, 3), np.uint8)  # an off-centre object on an empty background
    img[6:20, 25:41] = rng.integers(1, 255, (14, 16, 3), dtype=np.uint8)
    if patch is not None:  # texture everywhere, so that every candidate's patch shows something of its own
        img[:] = rng.integers(1, 255, img.shape, dtype=np.uint8)
    view = {"scene_id": "s", "view": 0, "eye": [0.4, -0.3, 0.45], "quat": (quat / np.linalg.norm(quat)).tolist(),
            "image_size": size, "image": img.tobytes(), "reference": True, "fx": 90.0, "fy": 90.0, "cx": 63.5,
            "cy": 47.5, "width": 128, "height": 96}  # fmt: skip
    cands = _table([_candidate([0.01 * i, -0.02, 0.25 + 0.01 * i], T.yaw_quat(0.3 * i)) for i in range(n)])
    if patch is not None:  # hands upside down below the camera, so that each palm centre is in its view
        flip = [T.quat_mul(T.yaw_quat(0.3 * i), np.array([0.0, 1, 0, 0])) for i in range(n)]
        cands = _table([_candidate([0.4 + 0.01 * i, -0.32, 0.25 + 0.01 * i], flip[i]) for i in range(n)])
    cands = cands.assign(view=0, grasp_type_index=[0, 3, 5, 7, 9], source="gm", grasp_type="pinch")
    scenes = pd.DataFrame({"scene_id": ["s"], "object_id": ["can_0"], "class_name": ["can"]})
    rolls = pd.DataFrame({"scene_id": "s", "candidate_id": cands.candidate_id, "outcome": "failure", "success": False,
                          "counted": True, "table_collision": False, "start_contact": False})  # fmt: skip
    catalog = pd.DataFrame({"object_id": ["can_0"], "split": ["test"]})
    params = {"image_size": 16, "val_fraction": 0.0, "balance": "none", "score_view": "reference", "crop": crop,
              "patch": patch}  # fmt: skip
    built = DS.build_split("test", scenes, pd.DataFrame([view]), cands, rolls, catalog, params, rng)
    g_path = write_parquet(built.grasps, tmp_path / "test.parquet", DS.DATASET_SCHEMA)
    v_path = write_parquet(built.views, tmp_path / "test_views.parquet", DS.DATASET_VIEW_SCHEMA)
    loaded = DS.load_grasp_data(str(g_path), str(v_path))  # predict_evaluative's input
    data = TM.trial_data(cands, view, 16, crop, patch)
    order = loaded.rows.set_index("candidate_id").index.get_indexer(cands.candidate_id)
    if patch is None:
        assert data.patches is None and loaded.patches is None
    else:
        np.testing.assert_array_equal(data.patches, loaded.patches[order])
        assert data.patches.shape == (n, 32, 32, 3) and data.patches.any(axis=(1, 2, 3)).all()
        assert len({p.tobytes() for p in data.patches}) == n  # one per candidate
    np.testing.assert_array_equal(data.grasp, loaded.grasp[order])
    np.testing.assert_array_equal(data.images[0], loaded.images[loaded.view_index[order[0]]])
    plain = DS.grasp_vectors(np.stack(cands["waypoints"]), np.tile(view["eye"], (n, 1)), np.tile(view["quat"], (n, 1)),
                             cands["grasp_type_index"].to_numpy())  # fmt: skip
    assert np.array_equal(data.grasp, plain) == (crop is None)  # the object crop moves the positions' origin
