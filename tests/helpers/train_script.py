"""Runs the `train` rule's script (workflow/scripts/train_evaluative.py) on a dataset's files, outside Snakemake:
the tests of what the script itself writes (validation predictions, the grasp counts of multi-view pairs)."""

from __future__ import annotations

import runpy
from pathlib import Path
from types import SimpleNamespace

ROOT = Path(__file__).resolve().parents[2]


class _Named(dict):
    __getattr__ = dict.__getitem__


def run_train_script(tmp_path: Path, grasps: Path, views: Path, **evaluative) -> dict[str, str]:
    """EM1 trained by the script on the `grasps` / `views` tables (scratch init, 32 px); `evaluative` overrides the
    training keys (width, epochs, patience, ...). Returns the output paths by name."""
    out = {k: str(tmp_path / f) for k, f in [("weights", "em1.pt"), ("table", "log.parquet"), ("figure", "lc.png"),
                                            ("val_predictions", "val.parquet")]}  # fmt: skip
    params = {"init": "scratch", "width": 0.125, "image_size": 32, "epochs": 2, "batch_size": 16, "lr": 1e-3,
              "weight_decay": 0.0, "patience": 1, "select_on": "scene_auc", "threads": 1, "standardise_grasp": False}  # fmt: skip
    smk = SimpleNamespace(
        wildcards=SimpleNamespace(model="em1"), input=_Named(grasps=str(grasps), views=str(views)),
        output=_Named(out), log=[str(tmp_path / "train.log")], threads=1, config={"seed": 0},
        params=SimpleNamespace(checkpoint=out["weights"] + ".checkpoint", network_seed=0,
                               evaluative=params | evaluative),
    )  # fmt: skip
    runpy.run_path(str(ROOT / "workflow/scripts/train_evaluative.py"), init_globals={"snakemake": smk})
    return out
