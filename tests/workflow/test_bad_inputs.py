"""Bad user input gets a clear message naming the row and file, or a counted conversion (docs/robustness.md): the
custom shape dataset's CSV."""

import cv2
import numpy as np
import pandas as pd
import pytest

from pipeline.shapes import datasets as shapes
from pipeline.shapes.custom import custom


def _disc(r: int, size=(40, 40), colour=False, dtype=np.uint8) -> np.ndarray:
    img = np.zeros(size, np.uint8)
    cv2.circle(img, (size[1] // 2, size[0] // 2), r, 255, -1)
    if colour:
        img = np.dstack([img, img // 2, img])
    return img.astype(dtype) * (257 if dtype == np.uint16 else 1)


def _dataset(tmp_path, rows, files):
    for name, content in files.items():
        path = tmp_path / name
        if isinstance(content, bytes):
            path.write_bytes(content)
        else:
            cv2.imwrite(str(path), content)
    pd.DataFrame(rows, columns=["file", "label", "split"]).to_csv(tmp_path / "s.csv", index=False)
    return tmp_path / "s.csv"


GOOD = {f"s{i}.png": _disc(5 + 3 * i) for i in range(4)}
ROWS = [("s0.png", "a", "train"), ("s1.png", "b", "train"), ("s2.png", "a", "test"), ("s3.png", "b", "test")]


def test_missing_empty_and_non_image_files_are_all_named(tmp_path):
    files = {**GOOD, "notes.png": b"this is text, not a png", "empty.png": b""}
    rows = [*ROWS, ("gone.png", "a", "train"), ("notes.png", "b", "train"), ("empty.png", "a", "train")]
    csv = _dataset(tmp_path, rows, files)
    with pytest.raises(shapes.DataError) as err:
        custom(tmp_path, csv, 28)
    msg = str(err.value)
    assert "3 unusable image rows" in msg
    assert "row 6 ('gone.png'): file not found" in msg
    assert "row 7 ('notes.png'): not an image OpenCV can read" in msg
    assert "row 8 ('empty.png'): empty file" in msg


@pytest.mark.parametrize(
    ("labels", "match"),
    [
        (["1", "2", "2.5", "1"], r"row 4: label '2.5' is not an integer"),
        (["1", "2", "", "1"], r"row 4: empty label"),
        (["cat", "dog", "dog", "7"], r"row 5: label '7' mixes integers and class names"),
    ],
)
def test_labels_that_are_not_integers_or_names(tmp_path, labels, match):
    csv = _dataset(tmp_path, [(f, lab, s) for (f, _, s), lab in zip(ROWS, labels, strict=True)], GOOD)
    with pytest.raises(shapes.DataError, match=match):
        custom(tmp_path, csv, 28)


def test_integer_labels_are_numbered_by_value(tmp_path):
    csv = _dataset(tmp_path, [(f, lab, s) for (f, _, s), lab in zip(ROWS, ["10", "3", "10", "3"], strict=True)], GOOD)
    data = custom(tmp_path, csv, 28)
    assert data.table.label.tolist() == [1, 0, 1, 0] and data.table.class_name.tolist() == ["10", "3", "10", "3"]


def test_grey_colour_16bit_odd_sizes_are_converted_and_counted(tmp_path):
    files = {
        "grey.png": _disc(8),
        "colour.png": _disc(8, colour=True),
        "deep.png": _disc(8, dtype=np.uint16),
        "wide.png": _disc(8, size=(30, 50)),
        "tiny.png": _disc(3, size=(9, 9)),
        "exact.png": _disc(8, size=(28, 28)),
        "inverted.png": 255 - _disc(8),
    }
    rows = [(f, "a" if k % 2 else "b", "train") for k, f in enumerate(files)]
    data = custom(tmp_path, _dataset(tmp_path, rows, files), 28)
    assert data.images.shape == (7, 28, 28) and data.images.dtype == np.uint8
    assert data.notes["colour converted to grey"] == 1
    assert data.notes["scaled to 8 bits"] == 1
    assert data.notes["resized"] == 5 and data.notes["non-square, stretched to square"] == 1
    assert data.notes["mostly white border (black on white? invert it)"] == 1
    # the conversions keep the shape: the grey, colour and 16-bit discs come out the same
    a, b, c = data.images[:3].astype(int)
    assert np.abs(a - c).max() <= 1 and ((a > 127) == (b > 60)).mean() > 0.98


def test_split_and_class_coverage(tmp_path):
    csv = _dataset(tmp_path, [*ROWS[:3], ("s3.png", "b", "validation")], GOOD)
    with pytest.raises(shapes.DataError, match=r"row 5: split 'validation'"):
        custom(tmp_path, csv, 28)
    csv = _dataset(tmp_path, [("s0.png", "a", "train"), ("s1.png", "a", "train"), ("s2.png", "c", "test")], GOOD)
    with pytest.raises(shapes.DataError, match=r"class 'c': test images but no train image"):
        custom(tmp_path, csv, 28)


# ----------------------------------------------------------------------------------------------
# Contradictory config settings fail at start-up, naming the key
# ----------------------------------------------------------------------------------------------
def _config(**sections):
    import yaml

    from tests.conftest import ROOT

    cfg = yaml.safe_load((ROOT / "config.yaml").read_text())
    for dotted, value in sections.items():
        node = cfg
        *head, last = dotted.split("__")
        for part in head:
            node = node.setdefault(part, {})
        node[last] = value
    return cfg


NONE = {c: 0 for c in __import__("pipeline.objects.classes", fromlist=["CLASSES"]).CLASSES}


@pytest.mark.parametrize(
    ("settings", "match"),
    [
        ({"objects__counts": {**NONE, "box": 1, "cup": 1}, "objects__test_fraction": 0.3}, r"objects\.test_fraction: 0\.3 holds out no object"),
        ({"objects__counts": {**NONE, "box": 2, "cup": 1}, "objects__test_fraction": 0.1}, r"objects\.test_fraction: 0\.1 of 3 objects rounds to no test"),
        ({"grasping__gm__n_types": 7}, r"grasping\.gm\.n_types: 7 does not match the 10 demonstrated grasp types"),
        ({"shapes__datasets": ["animals", "mnsit"]}, r"shapes\.datasets\[1\]: 'mnsit' is neither built in"),
        ({"chop_eval__use_objects": True, "shapes__datasets": ["animals"]}, r"chop_eval\.use_objects: true"),
        ({"sim__random__standoff": [0.02, 0.0]}, r"sim\.random\.standoff"),
        ({"grasping__gm__prune_fraction": 0.0}, r"grasping\.gm\.prune_fraction: 0\.0 is not a fraction"),
        ({"grasping__gm__temperature": [1.0]}, r"grasping\.gm\.temperature: needs 2 values"),
    ],
)  # fmt: skip
def test_contradictory_settings_fail_naming_the_key(settings, match):
    from pipeline.config import validate_config
    from pipeline.core.config import ConfigError

    with pytest.raises(ConfigError, match=match):
        validate_config(_config(**settings))


def test_objects_test_fraction_zero_and_custom_dataset_names_are_fine():
    from pipeline.config import validate_config

    cfg = _config(objects__counts={**NONE, "box": 1}, objects__test_fraction=0.0,
                  shapes__custom={"mine": {"folder": "f", "csv": "f.csv"}}, shapes__datasets=["mine"])  # fmt: skip
    validate_config(cfg)


# ----------------------------------------------------------------------------------------------
# Grasps whose waypoints leave the workspace; scenes whose reference view sees nothing
# ----------------------------------------------------------------------------------------------
def test_waypoints_outside_the_workspace_are_a_counted_outcome():
    """A candidate wrist 3 m away, one below the table, one NaN and one zero quaternion: `invalid`, not counted,
    not executed; the good grasp beside them still succeeds (rows keep their order)."""
    from pipeline.sim import candidates as K
    from pipeline.sim import rollout as R
    from pipeline.sim import scenes as S

    row = dict(scene_id="t", placement="upright_turn", scale=1.0, mass_kg=0.3, friction=0.8, pos_x=0.0, pos_y=0.0,
               quat=[1, 0, 0, 0])  # fmt: skip
    sc = S.build_scene(row, S.primitive_object_xml("can", (0.033, 0.06)))
    w, c = K.side_power_grasp((0, 0), 0.033, 0.095)
    bad = np.repeat(w[None], 4, axis=0)
    bad[0, 3, 20] = 3.0  # x of the wrist at waypoint 3
    bad[1, -1, 22] = -0.2  # inside the table
    bad[2, 5, 0] = np.nan
    bad[3, :, 23:27] = 0.0
    waypoints = np.concatenate([bad, w[None]])
    assert R.valid_waypoints(waypoints, c).tolist() == [False, False, False, False, True]
    with R.Executor(nthread=2) as ex:
        res = ex.run(sc, waypoints, c).outcomes
    assert res.outcome.tolist() == ["invalid"] * 4 + ["success"]
    assert not res.counted[:4].any() and res.lift_gain_m[:4].isna().all()
    summary = R.summarise(res)
    assert summary["outcomes"]["invalid"] == 4 and summary["counted"] == 1 and summary["success_rate"] == 1.0


def test_a_scene_whose_reference_view_sees_nothing_is_counted(monkeypatch):
    """`random` aims it at the rest position, `gm` gives it no candidates; both name it in
    `scenes_without_cloud` (the candidates table's metadata), neither crashes."""
    from pipeline.grasping.generative import sources
    from pipeline.grasping.generative import stages as gm_stages

    empty = (np.zeros((0, 3), np.float32), np.zeros((0, 3), np.float32))
    monkeypatch.setattr(sources, "decode_cloud", lambda ref: empty)
    monkeypatch.setattr(gm_stages, "decode_cloud", lambda ref: empty)
    scenes = pd.DataFrame({"scene_id": ["a", "b"], "pos_x": [0.01, 0.0], "pos_y": [0.0, 0.02],
                           "settled_pos": [None, None]})  # fmt: skip
    views = pd.DataFrame({"scene_id": ["a", "b"], "reference": [True, True], "eye": [np.ones(3), np.ones(3)]})
    sim = {"candidates_per_scene": 3, "views_per_scene": 1, "random": {"approach_distance": 0.15,
           "direction_noise": 0.3, "standoff": [0.0, 0.015], "grasp_types": ["power"]}}  # fmt: skip
    rnd = sources.generate_candidates(scenes, views, sim, np.random.default_rng(0), "random")
    assert rnd.attrs[sources.BLIND_KEY] == ["a", "b"] and len(rnd) == 6
    gm = sources.generate_candidates(scenes, views, sim, np.random.default_rng(0), "gm", models=["stand-in"])
    assert gm.attrs[sources.BLIND_KEY] == ["a", "b"] and len(gm) == 0
