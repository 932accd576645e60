"""The background-part measure of M-RBI (pipeline/experiments/background.py, Section 3.5.1) and its inputs."""

import copy

import numpy as np
import pytest
import yaml
from scipy import sparse

from pipeline.chop import layers
from pipeline.core.seeds import rng_for
from pipeline.experiments import background as BG
from pipeline.shapes import datasets as shapes
from tests.conftest import ROOT


def test_a_part_placed_on_known_background_counts_as_background():
    matte = np.zeros((1, 20, 20), np.float32)
    matte[0, 2:8, 2:16] = 1.0  # the digit: a wide bar along the top (rows 2-7), the rest is background
    masks = BG.foreground_masks(matte, margin=1)
    assert masks[0, 8, 5] and not masks[0, 9, 5], "the mask is the matte dilated by the margin"
    # six layer-1 features: three on the bar, three on the background (x, y swapped they would change sides)
    x1 = np.array([3, 12, 14, 4, 6, 17])
    y1 = np.array([3, 4, 6, 12, 15, 18])
    zero = np.zeros(6, np.int64)
    r1 = layers.Realisations(zero, x1, y1, x1.astype(float), y1.astype(float), zero, zero, np.zeros((6, 0), np.int64),
                             sparse.identity(6, np.float32, format="csr"))  # fmt: skip
    # layer 2: part 0 on the digit, part 1 on the background, part 2 straddles (2 of 3 features off)
    sup = sparse.csr_matrix(np.array([[1, 1, 1, 0, 0, 0], [0, 0, 0, 1, 1, 1], [0, 0, 1, 1, 1, 0]], np.float32))
    frac = BG.background_fraction(sup, np.zeros(6, int), x1, y1, masks)
    np.testing.assert_allclose(frac, [0.0, 1.0, 2 / 3])
    r2 = layers.Realisations(*(np.zeros(3, np.int64),) * 5, np.array([0, 1, 2]), np.zeros(3, np.int64),
                             np.zeros((3, 0), np.int64), sup)  # fmt: skip
    table = BG.layer_fractions([r1, r2], np.zeros(6, int), masks, n_parts=[6, 4])
    assert table.background_realisations.tolist() == [0.5, 2 / 3]
    assert table.background_parts.tolist() == [0.0, 2 / 3]  # layer 1: all six features carry part 0
    assert table.parts.tolist() == [6, 4] and table.parts_used.tolist() == [1, 3]


def test_mnist_rbi_mattes_come_with_the_same_images():
    plain = shapes.mnist_rbi(ROOT / "resources", 6, 3, rng_for(3, "s"), 28)
    data, matte = shapes.mnist_rbi_with_mattes(ROOT / "resources", 6, 3, rng_for(3, "s"), 28)
    np.testing.assert_array_equal(plain.images, data.images)
    assert matte.shape == data.images.shape and matte.max() <= 1.0
    ink = matte > 0.9
    assert ink.any() and data.images[ink].min() >= 0.9 * 255 - 1, "full ink is white whatever the photograph"


def test_selection_is_a_config_key_whose_error_names_it():
    from pipeline.config import validate_config
    from pipeline.core.config import ConfigError

    config = yaml.safe_load((ROOT / "config.yaml").read_text())
    assert validate_config(copy.deepcopy(config))["chop"]["selection"] == "mdl"
    config["chop"]["selection"] = "greedy"
    with pytest.raises(ConfigError, match=r"chop\.selection"):
        validate_config(config)
