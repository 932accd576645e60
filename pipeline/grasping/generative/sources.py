"""Candidate sources and the generate_grasps stage body: candidate grasps for every scene of a shard (Section 5.3.3
step 3; the thesis's source is the generative model of Section 5.2).

`SOURCES` maps `sim.candidate_source` to a function (scenes, views, sim config, rng, **context) -> a table of
`SCHEMAS[source]`: `gm`, the generative model (pipeline.grasping.generative.stages.generate_gm; context: the learned
`models` and the `gm` parameters), and `random` (pipeline.sim.candidates.random_candidates around each scene's
reference cloud, the random baseline of later comparisons). A new source is one more entry, and
`sim.candidate_source`'s enum in the config schema names it.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
import pandas as pd

from pipeline.grasping.generative import generation as GN
from pipeline.grasping.generative import stages as gm_stages
from pipeline.sim import candidates as K
from pipeline.sim.views import decode_cloud

Source = Callable[[pd.DataFrame, pd.DataFrame, Mapping[str, Any], np.random.Generator], pd.DataFrame]


def generate_random(
    scenes: pd.DataFrame, views: pd.DataFrame, sim: Mapping[str, Any], rng: np.random.Generator
) -> pd.DataFrame:
    """The `random` candidate source over every scene's reference cloud."""
    rnd = sim["random"]
    refs = views[views["reference"]].set_index("scene_id")
    tables, blind = [], []
    for _, row in scenes.iterrows():
        pts, nrm = decode_cloud(refs.loc[row["scene_id"]])
        if len(pts) == 0:  # the object is out of the reference view: approach where it rests instead (counted)
            blind.append(str(row["scene_id"]))
            rest = row.get("settled_pos")
            x, y = (rest[0], rest[1]) if rest is not None and len(rest) == 3 else (row["pos_x"], row["pos_y"])
            pts = np.array([[x, y, 0.05]], np.float32)
            nrm = np.array([[0, 0, 1.0]], np.float32)
        cand = K.random_candidates(
            pts,
            nrm,
            rng,
            int(sim["candidates_per_scene"]),
            n_views=int(sim["views_per_scene"]),
            approach_distance=float(rnd["approach_distance"]),
            direction_noise=float(rnd["direction_noise"]),
            standoff=tuple(rnd["standoff"]),
            grasp_types=tuple(rnd["grasp_types"]),
        )
        tables.append(K.candidates_table(str(row["scene_id"]), cand, "random"))
    out = pd.concat(tables, ignore_index=True) if tables else pd.DataFrame(columns=K.CANDIDATE_SCHEMA.names)
    out.attrs[BLIND_KEY] = blind
    return out


#: `DataFrame.attrs` key (and candidates-table metadata key) of the scenes whose reference view saw no object
#: (docs/robustness.md): `random` aims those at the object's rest position, `gm` gives them no candidates.
BLIND_KEY = "scenes_without_cloud"


SOURCES: dict[str, Source] = {
    "gm": gm_stages.generate_gm,
    "random": lambda scenes, views, sim, rng, **_: generate_random(scenes, views, sim, rng),
}
#: The candidate table's schema per source (GM adds type index, model, rank, likelihood parts, selection stage).
SCHEMAS = {"gm": GN.GM_CANDIDATE_SCHEMA, "random": K.CANDIDATE_SCHEMA}


def generate_candidates(
    scenes: pd.DataFrame,
    views: pd.DataFrame,
    sim: Mapping[str, Any],
    rng: np.random.Generator,
    source: str = "gm",
    split: str | None = None,
    **context: Any,
) -> pd.DataFrame:
    """Candidates of every scene from `source` (a key of `SOURCES`), as a `SCHEMAS[source]` table; `context` goes
    to the source (gm: `models`, `gm`, `log`).  Training scenes execute `sim.training_candidates_per_scene` when it
    is set (5.3.3 step 3 executes 10 of each type there, the data of the evaluative networks), the others
    `sim.candidates_per_scene`."""
    if source not in SOURCES:
        raise ValueError(f"sim.candidate_source {source!r}: known sources are {sorted(SOURCES)}")
    return SOURCES[source](scenes, views, candidate_settings(sim, split), rng, **context)


def candidate_settings(sim: Mapping[str, Any], split: str | None) -> dict[str, Any]:
    """`sim` with `candidates_per_scene` resolved for `split`."""
    out = dict(sim)
    per_train = sim.get("training_candidates_per_scene")
    if split == "train" and per_train:
        out["candidates_per_scene"] = int(per_train)
    return out
