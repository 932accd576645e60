"""The simulation stage bodies on primitive objects, without Snakemake: schemas, seeds, decoding."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
import yaml  # noqa: E402

from pipeline.config import validate_config  # noqa: E402
from pipeline.core.formats import read_parquet, write_parquet  # noqa: E402
from pipeline.grasping.generative import sources as SRC  # noqa: E402
from pipeline.sim import candidates as K  # noqa: E402
from pipeline.sim import catalog as CAT
from pipeline.sim import rollout as R  # noqa: E402
from pipeline.sim import scene_sampling as SAMP  # noqa: E402
from pipeline.sim import scenes as S  # noqa: E402
from pipeline.sim import stages as SS  # noqa: E402
from pipeline.sim import views as SV


@pytest.fixture(scope="module")
def sim():
    cfg = validate_config(yaml.safe_load(open(SS.__file__.replace("pipeline/sim/stages.py", "config.yaml"))))
    s = cfg["sim"]
    s.update(scenes_per_shard=2, views_per_scene=3, candidates_per_scene=3)
    return s


def test_stages_end_to_end(tmp_path, sim):
    catalog = CAT.write_primitive_objects(tmp_path / "prims")
    scenes = SS.sample_scenes(catalog, sim, "train", 0, np.random.default_rng(0), seed=1)
    assert scenes.settled_pos.isna().all()  # drawn, not yet settled
    scenes = SS.settle_scenes(scenes, sim)
    write_parquet(scenes, tmp_path / "scenes.parquet", S.SCENE_SCHEMA)
    scenes = read_parquet(tmp_path / "scenes.parquet")
    assert scenes.at_rest.all() and all(len(p) == 3 for p in scenes.settled_pos)
    rows = []
    for _, row in scenes.iterrows():
        rows += SS.render_scene_views(row.to_dict(), sim, np.random.default_rng(2), "ray", robot_view=True)
    import pandas as pd

    views = pd.DataFrame(rows, columns=SV.VIEW_SCHEMA.names)
    write_parquet(views, tmp_path / "views.parquet", SV.VIEW_SCHEMA)
    views = read_parquet(tmp_path / "views.parquet")
    assert len(views) == 2 * 4 and set(views.view) == {-1, 0, 1, 2}
    ref = views[views.reference]
    assert len(ref) == 2
    pts, nrm = SV.decode_cloud(ref.iloc[0])
    assert len(pts) > 100 and pts.shape == nrm.shape
    assert (views[~views.reference].n_points == 0).all()
    img = SV.decode_image(views.iloc[0])
    assert img.shape == (224, 224, 3) and img.any()
    cands = SRC.generate_candidates(scenes, views, sim, np.random.default_rng(3), "random")
    write_parquet(cands, tmp_path / "cands.parquet", K.CANDIDATE_SCHEMA)
    cands = read_parquet(tmp_path / "cands.parquet")
    assert len(cands) == 6 and set(cands.source) == {"random"}
    w, c = K.unpack(cands)
    assert w.shape == (6, 10, 27) and c.shape == (6, 20)
    assert np.allclose(np.linalg.norm(w[..., 23:27], axis=-1), 1)
    assert (cands.view.between(0, 2)).all()
    out = SS.run_rollouts(
        scenes, cands.head(2), {**sim, "mcap": {"grasps_per_shard": 1, "rate_hz": 5.0}}, tmp_path / "r.mcap"
    )
    write_parquet(out, tmp_path / "r.parquet", SS.ROLLOUT_SCHEMA)
    back = read_parquet(tmp_path / "r.parquet")
    assert len(back) == 2 and set(back.outcome) <= set(R.OUTCOMES)
    # joinable with the candidates by (scene_id, candidate_id) and with the views by (scene_id, view)
    joined = back.merge(cands, on=["scene_id", "candidate_id"], suffixes=("", "_c")).merge(
        views, on=["scene_id", "view"], suffixes=("", "_v")
    )
    assert len(joined) == 2 and (joined.view == joined.view_c).all()


def test_figures(sim):
    import matplotlib

    matplotlib.use("Agg")
    import pandas as pd

    scene = (
        SAMP.sample_scenes(
            pd.DataFrame({"object_id": ["a"], "class_name": ["can"], "model_path": ["x"]}),
            1,
            np.random.default_rng(0),
            split="train",
            shard=0,
        )
        .iloc[0]
        .to_dict()
    )
    fig = SS.figure_cameras(scene, sim["robot_camera"])
    assert len(fig.axes) == 1


def test_an_unknown_candidate_source_is_named(sim):
    import pandas as pd

    with pytest.raises(ValueError, match="known sources are \\['gm', 'random'\\]"):
        SRC.generate_candidates(pd.DataFrame(), pd.DataFrame({"reference": []}), sim, np.random.default_rng(0), "em1")


def _inside_box(points, pos, quat, half, tol):
    """Share of points within `tol` of the box (half extents, frame at its base centre) at pose (pos, quat)."""
    from pipeline.core import transforms as T

    local = (np.asarray(points, float) - pos) @ T.quat_to_mat(np.asarray(quat, float))
    centre = np.array([0, 0, half[2]])
    return float((np.abs(local - centre) <= np.asarray(half) + tol).all(axis=1).mean())


@pytest.mark.parametrize("backend", ["ray", "gl"])
def test_views_show_the_settled_scene_the_grasps_run_on(sim, backend, monkeypatch):
    """A box dropped in a random orientation tips over while settling: its views must show where it rests (the
    scenes table's pose, the rollouts' initial state), not where it was placed."""
    from pipeline.core import transforms as T

    if backend == "gl" and SS.resolve_backend("auto") != "gl":
        pytest.skip("no EGL/OSMesa here")
    half = (0.02, 0.03, 0.05)
    src = S.primitive_object_xml("box", half)
    monkeypatch.setattr(SS, "object_source", lambda row, root=".": src)
    row = dict(scene_id="tilt", placement="random", scale=1.0, mass_kg=0.3, friction=0.8, pos_x=0.01, pos_y=-0.02,
               quat=T.random_quat(np.random.default_rng(3)).tolist(), cam_azimuth=[0.4, 2.0, 4.0],
               cam_elevation=np.radians([40.0, 50.0, 35.0]).tolist(), cam_distance=[0.6, 0.55, 0.7],
               cam_target=[[0.0, 0.0, 0.0]] * 3, reference_view=0)  # fmt: skip
    row = S.settle_row(row, src)
    sc = S.build_scene(row, src, with_hand=False)
    o = sc.object_qpos
    placed = sc.model.qpos0[o : o + 7]
    views = SS.render_scene_views(row, {**sim, "camera": {**sim["camera"], "clouds": "all"}}, np.random.default_rng(0),
                                  backend)  # fmt: skip
    for v in views:
        pts = SV.decode_cloud(v)[0] - np.asarray(v["shift"])
        assert len(pts) > 200
        assert _inside_box(pts, row["settled_pos"], row["settled_quat"], half, 0.006) > 0.99
        assert _inside_box(pts, placed[:3], placed[3:], half, 0.006) < 0.8
    # and the rollouts start from that pose
    hand_scene = S.build_scene(row, src)
    state = R.settled_state(hand_scene)
    adr = 1 + hand_scene.object_qpos  # mjSTATE_FULLPHYSICS: time, then qpos
    assert np.allclose(state[adr : adr + 3], row["settled_pos"])
    assert np.allclose(state[adr + 3 : adr + 7], row["settled_quat"])
