"""The paired trial's methods (thesis Section 5.6, Table 5.5, Figure 5.14) and how each ranks a scene's candidates.

A method is a `Ranker`: a function (candidates of one scene, its reference view row, rng) -> scores, higher first.
`gm` ranks by GM's likelihood rank (5.2.4), `random` by a seeded shuffle, and an evaluative method (`gea1` = EM1,
`gea2` = EM2; 5.3.1, 5.3.2; beyond the thesis `geal` = EM-L, on grasp-centred patches) by the network's predicted
success on the candidates seen in the reference view (`network_rankers`, `trial_data`).  `pipeline.grasping.evaluation.trial` executes each method's top feasible pick.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from pipeline.sim import candidates as K
from pipeline.sim import views as SV

LOG = logging.getLogger("pipeline.grasping.evaluation.trial")  # the trial's log

#: The thesis's names of the methods (Table 5.5, Figure 5.14).
METHOD_NAMES = {"gm": "GM", "gea1": "GEA1", "gea2": "GEA2", "geal": "GEA-L", "random": "random"}
#: Evaluative method -> the network it ranks with (5.3.1, 5.3.2).
NETWORKS = {"gea1": "em1", "gea2": "em2", "geal": "eml"}  # geal: EM-L, the grasp-centred network (beyond 5.6)
#: Pairs of Table 5.5 (row method, column method), then each against random; then GEA-L's (beyond the thesis).
PAIRS = (("gea1", "gm"), ("gea2", "gm"), ("gea1", "gea2"), ("gm", "random"), ("gea1", "random"), ("gea2", "random"),
         ("geal", "gm"), ("geal", "gea1"), ("geal", "random"))  # fmt: skip


Ranker = Callable[[pd.DataFrame, Mapping[str, Any], np.random.Generator], np.ndarray]


def rank_gm(cands: pd.DataFrame, view: Mapping[str, Any], rng: np.random.Generator) -> np.ndarray:
    """GM's own order (5.2.4): its log-likelihood rank among all survivors (`rank`, 0 best), else log-likelihood."""
    del view, rng
    if "rank" in cands and cands["rank"].notna().all():
        return -cands["rank"].to_numpy(float)
    return cands["log_likelihood"].to_numpy(float)


def rank_random(cands: pd.DataFrame, view: Mapping[str, Any], rng: np.random.Generator) -> np.ndarray:
    """A seeded shuffle: the rank a method with no information gives (the trial's floor)."""
    del view
    return rng.permutation(len(cands)).astype(float)


def network_ranker(predict: Callable[[Any, Any], np.ndarray], model: Any, to_data: Callable[..., Any]) -> Ranker:
    """A ranker from an evaluative network: `to_data(cands, view)` builds its input (a `GraspData` of the scene's
    candidates, each seen in the reference view) and `predict(model, data)` returns P(success) per candidate."""

    def rank(cands: pd.DataFrame, view: Mapping[str, Any], rng: np.random.Generator) -> np.ndarray:
        del rng
        return np.asarray(predict(model, to_data(cands, view)), float).reshape(len(cands))

    return rank


RANKERS: dict[str, Ranker] = {"gm": rank_gm, "random": rank_random}


def trial_data(
    cands: pd.DataFrame, view: Mapping[str, Any], image_size: int, crop: Mapping[str, Any] | None = None, patch=None
) -> Any:
    """The evaluative networks' input for one scene's candidates: a `GraspData` (pipeline.grasping.evaluative.dataset)
    of the reference view's colourised image and the candidates' grasp vectors in that view, made by the dataset's
    own `network_inputs` (the same crop, resize and camera frame as build_dataset; `crop`: the model file's, None:
    the middle crop; `patch`: EM-L's, patches.patch_params, its patches then in `patches`); labels unknown."""
    from pipeline.grasping.evaluative import dataset as DS
    from pipeline.grasping.evaluative import inputs as INP

    w, _ = K.unpack(cands)
    n = len(cands)
    eye = np.broadcast_to(np.asarray(view["eye"], float), (n, 3))
    quat = np.broadcast_to(np.asarray(view["quat"], float), (n, 4))
    crop, cams = INP.crop_params(crop), INP.camera_columns(view)
    wps = w.reshape(n, -1) if n else np.zeros((0, DS.GRASP_DIM - DS.NTYPES))
    types, index = DS.grasp_type_indices(cands), np.zeros(n, np.int64)
    image, grasp, patches = DS.network_inputs(
        SV.decode_image(view)[None], cams, wps, eye, quat, types, index, image_size, crop, patch
    )
    cls = {c: i for i, c in enumerate(getattr(DS, "CLASSES", ()))}
    return DS.GraspData(
        images=image,
        view_class=np.array([cls.get(str(view.get("class_name", "")), -1)], np.int64),
        view_index=np.zeros(n, np.int64),
        grasp=grasp.astype(np.float32),
        label=np.zeros(n, np.int64),
        weight=np.ones(n, np.float32),
        rows=cands[["scene_id", "candidate_id"]].reset_index(drop=True),
        patches=patches,
    )


def network_rankers(weights: Mapping[str, str | Path], log: logging.Logger = LOG) -> dict[str, Ranker]:
    """Rankers of the evaluative methods from their weights ({"gea1": em1.pt, ...}): the network rebuilt from the
    file (`pipeline.grasping.evaluative.model_files.load_model`, weights_only) and `predict(model, data)` on
    `trial_data`."""
    if not weights:
        return {}
    from pipeline.grasping.evaluative import local_net as LN
    from pipeline.grasping.evaluative import model_files as MF
    from pipeline.grasping.evaluative import training as TRN

    out = {}
    for method, path in weights.items():
        model = MF.load_model(path)
        size, crop, patch = int(model.spec.image_size), getattr(model, "crop", None), getattr(model, "patch", None)
        if model.spec.name == "eml":  # EM-L: the patches of the reference view, each grasp's its own view
            to_data = lambda c, v, size=size, crop=crop, patch=patch: LN.patch_data(trial_data(c, v, size, crop, patch))  # noqa: E731
        else:
            to_data = lambda c, v, size=size, crop=crop: trial_data(c, v, size, crop)  # noqa: E731
        out[method] = network_ranker(TRN.predict, model, to_data)
        log.info("%s ranks with %s (%s, %d px input)", method, model.spec.name, path, size)
    return out
