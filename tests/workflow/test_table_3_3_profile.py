"""profiles/mnist_rot_thesis.yaml, Table 3.3 at the thesis's sizes (Section 3.5.1): it validates, sets the thesis's
split sizes and every method, and its CHOP targets dry-run: learning, inference and classification of CS, M-R and
M-RBI, the Table 3.3 table, and the Section 6.3 hybrid on M-R."""

import re

import pytest
import yaml
from snakemake.utils import update_config

from pipeline.config import validate_config
from tests.conftest import ROOT, run_snakemake

PROFILE = ROOT / "profiles" / "mnist_rot_thesis.yaml"


def test_profile_validates_at_the_thesis_sizes_with_every_method():
    config = yaml.safe_load((ROOT / "config.yaml").read_text())
    update_config(config, yaml.safe_load(PROFILE.read_text()))
    c = validate_config(config)
    sizes = {d: c["shapes"]["sizes"][d] for d in ("mnist_rot", "mnist_rbi", "convex")}
    assert sizes == {"mnist_rot": {"train": 12000, "test": 50000}, "mnist_rbi": {"train": 12000, "test": 50000},
                     "convex": {"train": 8000, "test": 50000}}  # fmt: skip
    cls = c["chop_eval"]["classify"]
    assert set(c["chop_eval"]["classify_datasets"]) == {"convex", "mnist_rot", "mnist_rbi"}
    assert set(cls["methods"]) == {"chop", "hog_svm", "cnn", "pixels_knn"} and cls["hog_solver"] == "sgd"
    assert (cls["repeats"], cls["train_fraction"], cls["test_fraction"]) == (1, 1.0, 1.0)


@pytest.mark.dag
def test_profile_chop_targets_dry_run(tmp_path):
    hybrid = "results/chop/hybrid/hybrid.md"
    out = run_snakemake("-n", "results/chop/table_3_3.md", hybrid, "--configfile", str(PROFILE), cwd=tmp_path).stdout
    counts = dict(re.findall(r"^(\w+)\s+(\d+)$", out, flags=re.M))
    # the Section 6.3 hybrid at the thesis's M-R size: one job, M-R only (animals is not in this profile)
    assert counts.get("hybrid") == "1" and "random CNN on mnist_rot\n" in out and "chop/animals" not in out
    for rule in ("prepare_shapes", "extract_features", "vocabulary", "infer", "classify"):
        assert counts.get(rule) == "3", (rule, counts)
    assert counts.get("classification_tables") == "1"
    for ds in ("convex", "mnist_rot", "mnist_rbi"):
        assert f"results/chop/{ds}/classification_summary.parquet" in out
