"""The simulation stage bodies on primitive objects, without Snakemake: schemas, seeds, decoding."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
import yaml  # noqa: E402

from pipeline.core.config import validate_config  # noqa: E402
from pipeline.core.io import read_parquet, write_parquet  # noqa: E402
from pipeline.grasping import candidates as K  # noqa: E402
from pipeline.grasping import sources as G  # noqa: E402
from pipeline.sim import scenes as S  # noqa: E402
from pipeline.sim import stages as SS  # noqa: E402


@pytest.fixture(scope="module")
def sim():
    cfg = validate_config(yaml.safe_load(open(SS.__file__.replace("pipeline/sim/stages.py", "config.yaml"))))
    s = cfg["sim"]
    s.update(scenes_per_shard=2, views_per_scene=3, candidates_per_scene=3)
    return s


def test_stages_end_to_end(tmp_path, sim):
    catalog = SS.write_primitive_objects(tmp_path / "prims")
    scenes = SS.sample_scenes(catalog, sim, "train", 0, np.random.default_rng(0), seed=1)
    write_parquet(scenes, tmp_path / "scenes.parquet", S.SCENE_SCHEMA)
    scenes = read_parquet(tmp_path / "scenes.parquet")
    rows = []
    for _, row in scenes.iterrows():
        rows += SS.render_scene_views(row.to_dict(), sim, np.random.default_rng(2), "ray", robot_view=True)
    import pandas as pd

    views = pd.DataFrame(rows, columns=SS.VIEW_SCHEMA.names)
    write_parquet(views, tmp_path / "views.parquet", SS.VIEW_SCHEMA)
    views = read_parquet(tmp_path / "views.parquet")
    assert len(views) == 2 * 4 and set(views.view) == {-1, 0, 1, 2}
    ref = views[views.reference]
    assert len(ref) == 2
    pts, nrm = SS.decode_cloud(ref.iloc[0])
    assert len(pts) > 100 and pts.shape == nrm.shape
    assert (views[~views.reference].n_points == 0).all()
    img = SS.decode_image(views.iloc[0])
    assert img.shape == (224, 224, 3) and img.any()
    cands = G.generate_candidates(scenes, views, sim, np.random.default_rng(3), "random")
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
    assert len(read_parquet(tmp_path / "r.parquet")) == 2


def test_figures(sim):
    import matplotlib

    matplotlib.use("Agg")
    import pandas as pd

    scene = (
        S.sample_scenes(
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
        G.generate_candidates(pd.DataFrame(), pd.DataFrame({"reference": []}), sim, np.random.default_rng(0), "em1")
