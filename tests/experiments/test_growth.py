"""Growth plumbing (Sections 3.4.1-3.4.3): unit selection, the linear baseline, the table and the figure."""

import numpy as np
import pandas as pd
import pytest

from pipeline.experiments import growth


def toy(classes=("a", "b", "c"), per_split=4, objects=False):
    rows, imgs = [], []
    for c_i, c in enumerate(classes):
        for split in ("train", "test"):
            for k in range(per_split):
                row = dict(class_name=c, split=split, label=c_i)
                if objects:
                    row.update(object_id=f"{c}{k % 2}", view_azimuth=float(k), view_elevation=30.0)
                rows.append(row)
                img = np.zeros((28, 28), np.uint8)
                img[5 + c_i : 20, 8 + k : 12 + k] = 255
                imgs.append(img)
    return pd.DataFrame(rows), np.stack(imgs)


def test_linear_baseline_scales_the_first_point():
    np.testing.assert_allclose(growth.linear_baseline([1, 2, 5], [3.0, 4.0, 9.0]), [3, 6, 15])
    np.testing.assert_allclose(growth.linear_baseline([2, 4], [3.0, 4.0]), [3, 6])


def test_class_units_grow_by_class_and_cap():
    meta, imgs = toy()
    units = growth.class_units(meta, imgs, [1, 2, 5], per_class=2, n_test=3, rng=np.random.default_rng(0))
    assert [u.n for u in units] == [1, 2, 3]
    assert [len(u.train) for u in units] == [2, 4, 6]
    assert units[0].names == ["a"] and units[2].names == ["a", "b", "c"]
    # nested: the 2-class training set contains the 1-class one
    assert any(np.array_equal(units[1].train[i], units[0].train[0]) for i in range(4))


def test_object_and_view_units():
    meta, imgs = toy(objects=True)
    objs = growth.object_units(meta, imgs, [1, 2, 3], "a", n_test=2, rng=np.random.default_rng(0))
    assert [u.n for u in objs] == [1, 2]  # class a has two objects
    views = growth.view_units(meta, imgs, [1, 2, 9], "a", n_test=2, rng=np.random.default_rng(0))
    assert [len(u.train) for u in views] == [1, 2]
    with pytest.raises(ValueError, match="object_id"):
        growth.view_units(*toy(), [1], "a", 2, np.random.default_rng(0))


def test_rotation_stand_in_views():
    meta, imgs = toy()
    units = growth.rotation_units(meta, imgs, [1, 3], "b", n_test=4, rng=np.random.default_rng(0))
    assert [len(u.train) for u in units] == [1, 3] and len(units[0].test) == 4
    np.testing.assert_array_equal(
        units[1].train[0], imgs[np.flatnonzero((meta.class_name == "b") & (meta.split == "train"))[0]]
    )
    assert growth.rotate(units[1].train[0], 90).sum() > 0


def test_run_table_and_plot(tmp_path):
    meta, imgs = toy()
    units = growth.class_units(meta, imgs, [1, 2, 3], 2, 2, np.random.default_rng(0))

    def learn(train):  # a fake vocabulary: 6 layer-1 parts, len(train) layer-2 parts
        n = len(train)
        parts = pd.DataFrame({"layer": [1] * 6 + [2] * n, "value": [np.nan] * 6 + list(np.linspace(0.5, 0.9, n))})
        return parts, n

    df = growth.run("classes", "toy", units, learn, lambda vocab, test: 0.001 * len(test), top_parts=2)
    assert list(df.columns) == growth.GROWTH_SCHEMA.names
    l2 = df[df.layer == 2]
    np.testing.assert_allclose(l2.n_parts, [2, 4, 6])
    np.testing.assert_allclose(l2.n_parts_baseline, [2, 4, 6])
    np.testing.assert_allclose(df[df.layer == 0].n_parts, [8, 10, 12])
    np.testing.assert_allclose(df[df.layer == 0].n_parts_baseline, [8, 16, 24])
    per_unit = df[df.layer == 0]
    np.testing.assert_allclose(per_unit.inference_ms, 1.0)
    np.testing.assert_allclose(per_unit.inference_baseline_ms, [1, 2, 3])
    assert per_unit.mdl_top.iloc[0] == pytest.approx(0.7)  # mean of the two best of (0.5, 0.9)
    np.testing.assert_allclose(per_unit.mdl_top_baseline, 0.7 * np.arange(1, 4))
    from pipeline.core.formats import save_figure

    save_figure(growth.plot(df, "toy"), tmp_path / "g.png")
    assert (tmp_path / "g.png").stat().st_size > 1000


def test_object_units_without_test_objects_time_on_unused_objects():
    meta, imgs = toy(objects=True)
    meta.loc[meta.class_name == "a", "split"] = "train"  # a small profile: every object of class a trains
    objs = growth.object_units(meta, imgs, [1], "a", n_test=2, rng=np.random.default_rng(0))
    learned = {meta.loc[i, "object_id"] for i in np.flatnonzero((meta.class_name == "a").to_numpy())
               if any(np.array_equal(imgs[i], t) for t in objs[0].train)}  # fmt: skip
    assert len(objs[0].test) == 2 and len(learned) >= 1


GROWTH = dict(units=[1, 2], images_per_class=2, test_images=2, object_class="a", animal_class="b", top_parts=2)


def test_select_units_picks_the_data_of_each_experiment():
    meta, imgs = toy(objects=True)
    warned = []
    rng = lambda: np.random.default_rng(3)  # noqa: E731
    source, units = growth.select_units("classes", meta, imgs, GROWTH, True, rng(), warned.append)
    assert source == "animals + objects" and [u.names for u in units] == [["a"], ["a", "b"]]
    same = growth.class_units(meta, imgs, [1, 2], 2, 2, rng())  # the same draws from the same generator
    assert all(np.array_equal(u.train, v.train) and np.array_equal(u.test, v.test) for u, v in zip(units, same))
    source, units = growth.select_units("objects", meta, imgs, GROWTH, True, rng())
    assert source == "objects (a)" and [u.n for u in units] == [1, 2]
    source, units = growth.select_units("views", meta, imgs, GROWTH, True, rng())
    assert source == "objects (a)" and [len(u.train) for u in units] == [1, 2]
    plain, plain_imgs = toy()
    source, units = growth.select_units("classes", plain, plain_imgs, GROWTH, False, rng())
    assert source == "animals"
    source, units = growth.select_units("objects", plain, plain_imgs, GROWTH, False, rng())
    assert source == "animals (b: each picture one object)" and [u.n for u in units] == [1, 2]
    assert not warned
    source, units = growth.select_units("views", plain, plain_imgs, GROWTH, False, rng(), warned.append)
    assert source == f"{growth.STAND_IN_VIEWS}: b" and [len(u.train) for u in units] == [1, 2]
    assert len(warned) == 1 and "stand-in" in warned[0]


def test_table_view_one_row_per_unit():
    meta, imgs = toy()
    units = growth.class_units(meta, imgs, [1, 2], 2, 2, np.random.default_rng(0))

    def learn(train):
        n = len(train)
        return pd.DataFrame({"layer": [1] * 6 + [2] * n, "value": [np.nan] * 6 + [0.5] * n}), n

    view = growth.table_view(growth.run("classes", "toy", units, learn, lambda v, t: 0.002 * len(t), 2))
    assert list(view.columns) == [
        "unit", "n_train", "mdl_top", "inference_ms", "parts (all)", "parts L1", "parts L2", "linear (all)"
    ]  # fmt: skip
    assert (
        view.unit.tolist() == [1, 2]
        and view["parts L2"].tolist() == [2, 4]
        and view["linear (all)"].tolist() == [8, 16]
    )
