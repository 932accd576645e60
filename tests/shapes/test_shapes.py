"""Shape datasets: real data read and checked, seeded derivations, user folders, table schema."""

import shutil

import cv2
import numpy as np
import pandas as pd
import pytest

from pipeline.core.seeds import rng_for
from pipeline.shapes import datasets as shapes
from pipeline.shapes.custom import custom
from tests.conftest import ROOT

RES = ROOT / "resources"


def test_vendored_checksums_pass():
    shapes.verify_checksums(RES, [*shapes.MNIST_FILES.values(), shapes.ANIMALS_FILE])


def test_corrupt_or_missing_file_is_named(tmp_path):
    shutil.copytree(RES, tmp_path / "res")
    target = tmp_path / "res" / shapes.MNIST_FILES["test_labels"]
    blob = bytearray(target.read_bytes())
    blob[100] ^= 0xFF
    target.write_bytes(bytes(blob))
    with pytest.raises(shapes.DataError, match="t10k-labels.idx1-ubyte.gz: checksum mismatch"):
        shapes.verify_checksums(tmp_path / "res", list(shapes.MNIST_FILES.values()))
    target.unlink()
    with pytest.raises(shapes.DataError, match="t10k-labels.idx1-ubyte.gz: file missing"):
        shapes.verify_checksums(tmp_path / "res", list(shapes.MNIST_FILES.values()))


def test_mnist_is_the_real_set():
    m = shapes.load_mnist(RES)
    assert m["train_images"].shape == (60000, 28, 28) and m["test_images"].shape == (10000, 28, 28)
    assert np.bincount(m["train_labels"]).tolist() == [5923, 6742, 5958, 6131, 5842, 5421, 5918, 6265, 5851, 5949]


def test_animals_protocol_per_class_and_disjoint():
    data = shapes.animals(RES, 50, 100, rng_for(0, "t"), 28)
    t = data.table
    assert t.groupby("split").size().to_dict() == {"train": 50, "test": 100}
    assert (t[t.split == "train"].groupby("label").size() == 5).all()
    assert set(np.unique(data.images)) <= {0, 255}
    flat = {im.tobytes() for im in data.images}
    assert len(flat) == len(data.images), "duplicates are dropped, so no image is in both splits"


def test_mnist_rot_rotates_and_is_seeded():
    a = shapes.mnist_rot(RES, 20, 10, rng_for(1, "s"), 28)
    b = shapes.mnist_rot(RES, 20, 10, rng_for(1, "s"), 28)
    c = shapes.mnist_rot(RES, 20, 10, rng_for(2, "s"), 28)
    np.testing.assert_array_equal(a.images, b.images)
    assert not np.array_equal(a.images, c.images)
    assert a.table.groupby("split").size().to_dict() == {"train": 20, "test": 10}


def test_rotation_by_pi_is_a_point_flip():
    img = np.zeros((1, 29, 29), np.uint8)
    img[0, 3:8, 5:9] = 255
    flipped = shapes.rotate(img, np.array([np.pi]))[0]
    np.testing.assert_array_equal(flipped, img[0, ::-1, ::-1])


def test_mnist_rbi_has_textured_backgrounds():
    data = shapes.mnist_rbi(RES, 10, 5, rng_for(3, "s"), 28)
    border = np.concatenate([data.images[:, 0, :], data.images[:, -1, :]], axis=1)
    assert border.std(axis=1).mean() > 3, "backgrounds are photographs, not flat"
    assert set(data.table["background"]) <= set(shapes.BACKGROUND_PHOTOS)


def test_convex_shapes_are_what_their_label_says():
    data = shapes.convex_shapes(40, 0, rng_for(4, "s"), 28)
    for im, lab in zip(data.images, data.table["label"]):
        assert cv2.connectedComponents(im)[0] == 2
        sol = shapes.solidity(im)
        assert (sol > 0.95) if lab == 1 else (sol < 0.8)
    assert set(data.table["class_name"]) == {"convex", "non_convex"}


def test_custom_dataset_and_its_errors(tmp_path):
    for i in range(4):
        img = np.zeros((40, 40), np.uint8)
        cv2.circle(img, (20, 20), 5 + 3 * i, 255, -1)
        cv2.imwrite(str(tmp_path / f"s{i}.png"), img)
    pd.DataFrame({"file": [f"s{i}.png" for i in range(4)], "label": ["big", "small", "big", "small"],
                  "split": ["train", "train", "test", "test"]}).to_csv(tmp_path / "shapes.csv", index=False)  # fmt: skip
    data = custom(tmp_path, tmp_path / "shapes.csv", 28)
    assert data.images.shape == (4, 28, 28)
    assert data.table["class_name"].tolist() == ["big", "small", "big", "small"]
    assert data.table["label"].tolist() == [0, 1, 0, 1]
    (tmp_path / "s2.png").unlink()
    with pytest.raises(shapes.DataError, match=r"row 4 \(.s2.png.\): file not found"):
        custom(tmp_path, tmp_path / "shapes.csv", 28)


def test_table_roundtrip(tmp_path):
    data = shapes.mnist(RES, 7, 3, rng_for(0, "x"), 28)
    data.table["extra"] = np.arange(10)
    from pipeline.core.formats import write_parquet

    write_parquet(shapes.to_table(data), tmp_path / "images.parquet")
    rows, images = shapes.load_images(tmp_path / "images.parquet")
    np.testing.assert_array_equal(images, data.images)
    assert list(rows.columns) == ["id", "split", "label", "class_name", "height", "width", "extra"]
    rows_tr, images_tr = shapes.load_images(tmp_path / "images.parquet", split="train")
    assert len(rows_tr) == 7 and images_tr.shape == (7, 28, 28)
