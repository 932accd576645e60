"""The generative grasp model GM of Kopicki et al. (thesis Section 5.2): parameters, learning from a demonstration
(contact models, Eq. 5.3-5.4, with the 5.2.5 normal filter; the hand configuration model, Eq. 5.5-5.6) and storage
without pickle.  The hand geometry the contact models measure against is `pipeline.grasping.generative.hand_geometry`;
transfer to a new cloud (Eq. 5.7) is `pipeline.grasping.generative.transfer` and grasp generation (Eq. 5.8)
`pipeline.grasping.generative.generation`.

What a stage calls:

    cloud = surface.surface_features(points, eye=eye)                        # Eq. 5.1-5.2
    model = learn_model(demo, cloud, view=v, model_id="power-0-v3")          # Eq. 5.3-5.6, one grasp x one view
    save_model(model, "results/grasping/gm/power-0-v3.npz"); load_model(...) # npz, no pickle
    models_summary(models)                                                   # grasp, view, link, n points

`GMParams` holds every default, each named after spec/grasp-generator-notes.md; the stage config mirrors it
(`GMParams.from_config`).  Where the notes and these defaults differ, the field's comment says why.

Frames: the hand's bodies as `pipeline.sim.hand.HandFK` computes them (the root `robot0:hand mount` is the "wrist"
of the waypoint layout); a link's pose is its body frame.  Quaternions are (w, x, y, z), their maths from
`pipeline.core.transforms`.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from pipeline.core import transforms as T
from pipeline.core.transforms import normalise, quat_rotate, rot_to_quat
from pipeline.grasping.generative.grasp_types import GRASP_TYPE_NAMES
from pipeline.grasping.generative.hand_geometry import CONTACT_LINKS, HandGeometry, hand_geometry
from pipeline.grasping.generative.surface import SurfaceCloud
from pipeline.sim import hand as H

#: The 18 finger actuators (all but WRJ1, WRJ0): the joints the configuration model evaluates (Eq. 5.5).
FINGER_CTRL = np.array([not a.startswith("WR") for a in H.ACTUATORS])
#: Column of each actuator's joint among the 24 joints.
ACTUATED_JOINT = np.array([H.JOINTS.index(a) for a in H.ACTUATORS])
#: The 10 grasp types (index = grasp_type_index): pipeline.grasping.generative.grasp_types, the pipeline's one source of them.
GRASP_TYPES = GRASP_TYPE_NAMES


@dataclass(frozen=True)
class GMParams:
    """Every GM default, named after spec/grasp-generator-notes.md (lengths in m, angles in rad unless _deg)."""

    # Surface features (Eq. 5.1-5.2)
    feature_radius: float = 0.015  # normals and curvatures over 15 mm
    # Contact models (Eq. 5.3-5.4, 5.2.5)
    contact_delta: float = 0.01  # delta: points within 1 cm of the link surface
    contact_lambda: float = 50.0  # lambda: weight exp(-lambda d^2), d in m
    normal_filter_deg: float = 90.0  # 5.2.5: drop points whose normal does not face the link within this angle
    # Notes: 50; single views leave some finger links 20-50 points, and 50 drops them.  20 keeps those links and
    # still gives a feature variance from 20 samples; below that a link's patch is a sliver of a few pixel rows.
    min_contact_points: int = 20
    feature_bandwidth_floor: float = 4.0  # 1/m; the prototype's floor so a single-shape model does not collapse
    feature_scott: bool = True  # bandwidth = std * n^(-1/6) (Scott, d = 2), floored
    # The wrist pose a demonstration's grip is learned at (`Demonstration.from_record`): "settled" (re-expressed on
    # the object's settled pose) or "commanded" (where the demonstrator put the wrist).  docs/generative.md
    grip_relation: str = "settled"
    # Hand configuration model (Eq. 5.5-5.6)
    config_kernels: int = 1000  # kernels spread along t in [-beta, beta] (Eq. 5.5's gamma range)
    config_beta: float = 1.0  # Eq. 5.5: gamma in [-beta, beta]; t > 0 extrapolates past the grip, t < 0 goes back
    config_bandwidth: float = 0.0157  # rad, finger joints only (0.9 deg)
    # Closing targets: the grip configuration moved this far along each flexed joint's demonstrated closing
    # direction (the notes: an extra closing waypoint up to ~30 deg further).  The position servos' force grows
    # with the target error until it saturates, so on 8 test scenes (40 GM grasps each) counted success was
    # 3.2 % with the demonstration's own servo error, 10.6 % at 0.524 rad, 16.8 % at 1.0, 15.9 % at 2.0.
    squeeze_rad: float = 1.0
    squeeze_min_travel: float = 0.02  # rad: joints the demonstration moved less than this are not squeezed
    # Which joints squeeze: "approach" (every joint moved since the approach's start) or "closing" (only those the
    # demonstrator's closing moved; a finger pre-shaped on the approach stays put).  docs/generative.md
    squeeze_joints: str = "approach"
    # Last waypoint's finger targets: "grip" = the grip configuration (the notes' layout: the hand arrives shaped,
    # then squeezes); "approach" = the demonstrated pre-grasp, the closing alone brings the fingers on.  On the
    # 10 % larger can, top-10 lifts: grip 29/30, approach 26/30 (3 views).
    grip_waypoint: str = "grip"
    # Query densities (Eq. 5.7)
    # Per (model, link), the notes' 5,000: 70 models x ~8 links = 2.7 M kernels, ~7 s of the budget to draw and
    # index on this machine; 2,000 (about 20 per square centimetre of a can's visible side) save ~4 s.
    query_kernels: int = 5000
    match_proposals: int = 8  # kernels proposed per cloud point when matching features (see generation)
    match_cutoff: float = 5.0  # feature distances beyond 5 bandwidths count as vanished weights
    match_retries: int = 100  # another point when all weights vanish ...
    bandwidth_doublings: int = 10  # ... then double the feature bandwidth, at most this often
    spin_exponent: float = 100.0  # spin s = pi exp(-100 ((k1 - k2) / k1)^2)
    flat_curvature: float = 5.0  # 1/m: |k| below this everywhere = flat patch, free spin (the prototype)
    position_bandwidth: float = 0.005  # 5 mm
    orientation_concentration: float = 200.0  # antipodal vMF-like on quaternions
    position_cutoff: float = 0.025  # 25 mm
    orientation_cutoff_deg: float = 58.0
    density_neighbours: int = 8  # kernels summed per look-up: the k nearest in the pose metric (see generation)
    density_bound: float = 4.0  # ... within this pose-metric distance (exp(-8) of a kernel's peak)
    missing_contact_log: float = -10.0  # log-density floor of a link that touches nothing ("missing contacts")
    # How Eq. 5.8's product over links enters the ranking: "sum" (the product as written, each link's density
    # scaled so a pose on one full-weight kernel scores ~0: a model with 15 modelled links sums 15 terms of at most
    # ~0, a pinch 1-3, so few-link precision types win the prunings), "mean" (their geometric mean) or "gain"
    # (each link's density relative to a missing contact's floor, so every touching link adds evidence: a constant
    # per model, which leaves the search within a model unchanged and ranks models by how many links touch).  On 16
    # test scenes (40 grasps each, squeeze 1.0): sum 10.4 % counted success, likelihood AUC 0.57, 0 power wraps
    # executed; gain 12.2 %, AUC 0.62, 109 power wraps of 475 (docs/generative.md).
    contact_normalise: str = "gain"
    # Generation (Eq. 5.8); the notes: 100k seeds, 30 + 470 steps on 16 cores in C++ (see benchmarks)
    n_seeds: int = 100_000
    prune_fraction: float = 0.1  # keep the top 10 %, twice (the thesis's two pruning stages)
    # Notes: 30 + 470 steps (C++, 16 cores).  Here each step of 10,000 candidates costs ~0.4 s and of 1,000 ~0.06 s,
    # so 10 + 60 keeps 1,000 candidates within the 2-core budget; the top log-likelihoods improve little after that.
    anneal_steps: tuple[int, int] = (10, 60)
    temperature: tuple[float, float] = (1.0, 0.1)  # linear
    step_translation: float = 0.002  # x temperature
    step_rotation_concentration: float = 1000.0  # / temperature^2
    step_joints: float = 0.0157  # x temperature (the configuration bandwidth)
    neighbour_refresh: int = 10  # steps between k-d tree look-ups of each candidate's nearest kernels
    neighbour_list: int = 8  # kernels kept per candidate and link between look-ups
    # The objective's kernels: "jit" (compiled per candidate, `pipeline.grasping.generative.jit`) or "numpy" (the
    # reference; the same terms to the last bits of float order)
    kernels: str = "jit"
    # Eq. 5.7's Monte Carlo draw of the query kernels: "compiled" (every member of a link in one compiled pass,
    # numba's generator seeded from the scene's stream) or "stream" (a loop drawing from numpy's stream, the code
    # before it); the same distribution, different samples (`jit_transfer`; docs/generative.md, "Speed")
    query_sampler: str = "compiled"
    threads: int = 1  # objective evaluation threads (chunks); 1 in the DAG, whose jobs already fill the cores
    # Collision term
    collision_exponent: float = 100.0  # each penetration costs exp(100 depth) - 1 ...
    collision_weight: float = 10.0  # ... times this per hand sphere (about the cloud points a sphere cap covers)
    table_weight: float = 10.0
    free_space_depth: float = 0.015  # single view: more than 1.5 cm behind the visible surface is free
    collision_voxel: float = 0.003
    collision_margin: float = 0.04  # distance field extends this far around the cloud (> any sphere radius)
    surface_lateral: float = 0.004  # a voxel is "behind" the surface only within this of a cloud point's normal
    sweep_fractions: tuple[float, ...] = (0.25, 0.5, 1.0)  # points back along the approach (1 = its start)
    sweep_inflation: float = 0.005  # hand spheres grow by this x fraction further out
    sweep_weight_gain: float = 1.0  # and weigh 1 + gain x fraction as much
    table_drop: float = 0.02  # candidates whose hand dips this far below the table are dropped
    # The table over the whole executed path (`support`): "path" also leaves out of the selection every survivor
    # whose collision spheres come below `table_clearance` above the table at any waypoint (fingers included) or
    # with the closing targets; "grip" only the objective's table term and `table_drop` (grip, swept palm).
    table_check: str = "path"
    table_clearance: float = 0.0  # m above the table top
    # Selection (5.2.5)
    n_types: int = 10
    global_fraction: float = 0.5  # half globally from the top, half spread evenly over the grasp types

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any] | None) -> GMParams:
        """Parameters from a config mapping (unknown keys are an error; lists become tuples)."""
        cfg = dict(cfg or {})
        names = {f.name for f in fields(cls)}
        unknown = set(cfg) - names
        if unknown:
            raise KeyError(f"unknown GM parameters: {sorted(unknown)}")
        return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in cfg.items()})

    def to_config(self) -> dict[str, Any]:
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}


#: The defaults, as one shared (frozen) instance for argument defaults.
DEFAULT_PARAMS = GMParams()


# ----------------------------------------------------------------------------------------------
# Demonstrations and learned models
# ----------------------------------------------------------------------------------------------
GRIP_RELATIONS = ("settled", "commanded")  # `grip_relation` values (`Demonstration.from_record`)


@dataclass
class Demonstration:
    """One demonstrated grasp, as a human demonstration would be recorded (5.2.1): hand poses along the approach
    and at the grip.  `approach` is the waypoint sequence the demonstrator ran (n x 27, pipeline.sim.hand's MuJoCo
    control order, world frame), its last row at the grip; `grip_joints` the 24 joint angles measured at the grip
    (fingers closed on the object), with the measured wrist (root) pose; `close_ctrl` the closing targets it used."""

    grasp_type: str
    approach: np.ndarray
    grip_joints: np.ndarray
    grip_pos: np.ndarray
    grip_quat: np.ndarray
    close_ctrl: np.ndarray
    grasp_type_index: int = -1
    object_id: str = ""

    def __post_init__(self):
        if self.grasp_type_index < 0 and self.grasp_type in GRASP_TYPES:
            self.grasp_type_index = GRASP_TYPES.index(self.grasp_type)

    @classmethod
    def from_record(cls, row: Mapping[str, Any], relation: str = "settled") -> Demonstration:
        """From a `pipeline.grasping.generative.demonstration.DEMO_SCHEMA` row; the approach is the commanded
        waypoints (run against the settled object).  The grip (`relation`, GMParams.grip_relation): "settled", the
        wrist re-expressed on the object's settled pose, which the views show (`grip_wrist_*_settled`); "commanded",
        where the demonstrator put it (`grip_wrist_*`), which differs where its closing moved the object."""
        if "found" in row and not row["found"]:
            raise ValueError(f"grasp type {row.get('grasp_type')!r} has no demonstration (found = False)")
        if relation not in GRIP_RELATIONS:
            raise ValueError(f"grasping.gm.grip_relation {relation!r}: one of {GRIP_RELATIONS}")
        suffix = "_settled" if relation == "settled" else ""
        return cls(
            grasp_type=str(row["grasp_type"]),
            grasp_type_index=int(row["grasp_type_index"]),
            approach=np.asarray(row["waypoints"], float).reshape(-1, H.NWAYPOINT),
            grip_joints=np.asarray(row["grip_joints"], float),
            grip_pos=np.asarray(row["grip_wrist_pos" + suffix], float),
            grip_quat=np.asarray(row["grip_wrist_quat" + suffix], float),
            close_ctrl=np.asarray(row["close_ctrl"], float),
            object_id=str(row.get("object_id", "")),
        )


@dataclass
class ContactModel:
    """Eq. 5.3 for one link: kernels = the link's pose in each contact point's surface frame, the point's surface
    feature r = (k1, k2) and the Eq. 5.4 weight; plus the link's feature bandwidth."""

    link: str
    pose_pos: np.ndarray  # (K, 3) link origin in the point's surface frame
    pose_quat: np.ndarray  # (K, 4) link orientation in the point's surface frame
    features: np.ndarray  # (K, 2)
    weights: np.ndarray  # (K,)
    bandwidth: np.ndarray  # (2,) 1/m
    distance: np.ndarray  # (K,) point-to-link-surface distance (m), for figures and summaries

    def __len__(self) -> int:
        return len(self.weights)


@dataclass
class ConfigModel:
    """Eq. 5.5-5.6: kernels along the demonstrated finger trajectory, t in [-1, beta], weight exp(-|t|)."""

    ctrl: np.ndarray  # (M, 20) actuator targets (finger columns evaluated, wrist columns carried)
    t: np.ndarray  # (M,)
    weights: np.ndarray  # (M,), sum 1
    bandwidth: float


@dataclass
class GraspModel:
    """One grasp x one view (5.2.5: 10 grasps x 7 views = 70 models)."""

    model_id: str
    grasp_type: str
    grasp_type_index: int
    view: int
    contacts: list[ContactModel]
    config: ConfigModel
    grip_pos: np.ndarray  # (3,) demonstrated wrist pose at the grip
    grip_quat: np.ndarray  # (4,)
    grip_ctrl: np.ndarray  # (20,)
    approach: np.ndarray  # (W, 27) demonstrated approach (world), last row at the grip
    close_ctrl: np.ndarray  # (20,)
    object_id: str = ""
    n_cloud: int = 0
    extra: dict = field(default_factory=dict)

    @property
    def links(self) -> tuple[str, ...]:
        return tuple(c.link for c in self.contacts)

    def approach_relative(self) -> tuple[np.ndarray, np.ndarray]:
        """Approach wrist poses relative to the grip wrist pose: (W, 3) positions and (W, 4) quaternions D_k with
        T_k = T_grip D_k, so a new grip T moves the approach rigidly as T D_k."""
        qg = normalise(self.grip_quat)
        inv = T.quat_conj(qg)
        pos = quat_rotate(np.broadcast_to(inv, (len(self.approach), 4)), self.approach[:, H.POS] - self.grip_pos)
        quat = T.quat_mul(np.broadcast_to(inv, (len(self.approach), 4)), normalise(self.approach[:, H.QUAT]))
        return pos, quat


def joints_to_ctrl(joints: np.ndarray) -> np.ndarray:
    """24 joint angles -> the 20 actuator targets that ask for them (the actuated joints' values)."""
    return np.asarray(joints, float)[..., ACTUATED_JOINT]


def learn_contacts(
    cloud: SurfaceCloud,
    xpos: np.ndarray,
    xmat: np.ndarray,
    geometry: HandGeometry,
    params: GMParams = GMParams(),
    links: Sequence[str] = CONTACT_LINKS,
) -> list[ContactModel]:
    """Contact models (Eq. 5.3-5.4) of every link with enough qualifying points, from body poses (B, 3), (B, 3, 3)
    of the hand at the grip (HandFK, one configuration).

    A point qualifies when its distance d to the link's collision surface is below delta and its normal faces the
    link (5.2.5: it differs from the link's contact normal, minus the outward surface normal at the nearest link
    point, by at most `normal_filter_deg`; the notes: "on the link's outer side of the point's normal").  Weight
    exp(-lambda d^2).  Kernel pose = the link's pose in the point's surface frame (z normal, x principal
    direction).  Feature bandwidth: per dimension std * n^(-1/6) (Scott), floored at `feature_bandwidth_floor`.
    """
    pts, nrm = cloud.points, cloud.normals
    frames = cloud.frames
    feats = cloud.features
    cos_max = np.cos(np.deg2rad(params.normal_filter_deg))
    out = []
    for link in links:
        b = geometry.link_body[link]
        local = (pts - xpos[b]) @ xmat[b]
        sdf, n_out = geometry.link_sdf(link, local)
        d = np.abs(sdf)
        n_world = n_out @ xmat[b].T
        facing = np.sum(nrm * -n_world, axis=1) > cos_max + 1e-12 if params.normal_filter_deg < 180 else True
        keep = (d < params.contact_delta) & facing
        if keep.sum() < params.min_contact_points:
            continue
        f = frames[keep]  # (K, 3, 3) point frame in world
        rel_rot = np.einsum("kji,jl->kil", f, xmat[b])  # F^T R_link
        rel_pos = np.einsum("kji,kj->ki", f, xpos[b] - pts[keep])
        r = feats[keep]
        k = len(r)
        bw = r.std(axis=0) * (k ** (-1 / 6) if params.feature_scott else 1.0)
        bw = np.maximum(bw, params.feature_bandwidth_floor)
        out.append(
            ContactModel(
                link=link,
                pose_pos=rel_pos,
                pose_quat=rot_to_quat(rel_rot),
                features=r.copy(),
                weights=np.exp(-params.contact_lambda * d[keep] ** 2),
                bandwidth=bw,
                distance=d[keep],
            )
        )
    return out


def learn_config(approach_ctrl: np.ndarray, grip_ctrl: np.ndarray, params: GMParams = GMParams()) -> ConfigModel:
    """Eq. 5.5-5.6.  The demonstrated configurations c_0..c_W (the approach's targets, then the grip) are
    parameterised by finger-joint path distance: t = -1 at the start, 0 at the grip; t < 0 interpolates back along
    the path, t > 0 extrapolates past the grip as Eq. 5.6 does with gamma = -t: h(t) = h_g + t (h_g - h_start).
    `config_kernels` kernels evenly over Eq. 5.5's gamma range [-beta, beta] (beta <= 1: the notes' [-1, 1] at
    beta = 1; a smaller beta keeps the kernels near the grip on both sides), weights exp(-|t|), clipped to the
    control ranges."""
    c = np.vstack([np.asarray(approach_ctrl, float).reshape(-1, H.NCTRL), np.asarray(grip_ctrl, float)[None]])
    seg = np.linalg.norm(np.diff(c[:, FINGER_CTRL], axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    total = s[-1]
    t_nodes = (s - total) / total if total > 1e-9 else np.linspace(-1, 0, len(c))
    t_nodes[-1] = 0.0
    t = np.linspace(-min(params.config_beta, 1.0), params.config_beta, params.config_kernels)
    kern = np.empty((len(t), H.NCTRL))
    back = t <= 0
    for j in range(H.NCTRL):
        kern[back, j] = np.interp(t[back], t_nodes, c[:, j])
    kern[~back] = c[-1] + t[~back, None] * (c[-1] - c[0])
    rng_ = H.ctrl_range()
    kern = np.clip(kern, rng_[:, 0], rng_[:, 1])
    w = np.exp(-np.abs(t))
    return ConfigModel(kern, t, w / w.sum(), params.config_bandwidth)


def learn_model(
    demo: Demonstration,
    cloud: SurfaceCloud,
    *,
    view: int = 0,
    model_id: str | None = None,
    params: GMParams = GMParams(),
    geometry: HandGeometry | None = None,
) -> GraspModel:
    """One GM model (one grasp x one view): contact models of every link (Eq. 5.3-5.4) from the view's cloud and
    the hand at the grip, and the configuration model (Eq. 5.5-5.6) from the demonstrated trajectory."""
    geometry = geometry or hand_geometry()
    xpos, xmat = geometry.fk(
        np.asarray(demo.grip_pos, float)[None],
        normalise(np.asarray(demo.grip_quat, float))[None],
        np.asarray(demo.grip_joints, float)[None],
    )
    contacts = learn_contacts(cloud, xpos[0], xmat[0], geometry, params)
    approach = np.asarray(demo.approach, float).reshape(-1, H.NWAYPOINT)
    grip_ctrl = joints_to_ctrl(demo.grip_joints)
    config = learn_config(approach[:, H.CTRL], grip_ctrl, params)
    return GraspModel(
        model_id=model_id or f"{demo.grasp_type}-v{view}",
        grasp_type=demo.grasp_type,
        grasp_type_index=int(demo.grasp_type_index),
        view=int(view),
        contacts=contacts,
        config=config,
        grip_pos=np.asarray(demo.grip_pos, float),
        grip_quat=normalise(np.asarray(demo.grip_quat, float)),
        grip_ctrl=grip_ctrl,
        approach=approach,
        close_ctrl=np.asarray(demo.close_ctrl, float),
        object_id=demo.object_id,
        n_cloud=len(cloud),
    )


# ----------------------------------------------------------------------------------------------
# Storage: npz of plain arrays + a JSON header (no pickle)
# ----------------------------------------------------------------------------------------------
def model_arrays(model: GraspModel) -> dict[str, np.ndarray]:
    """A model as a flat dict of arrays (what `save_model` writes)."""
    cs = model.contacts
    header = {
        "format": "pipeline.gm.v1",
        "model_id": model.model_id,
        "grasp_type": model.grasp_type,
        "grasp_type_index": model.grasp_type_index,
        "view": model.view,
        "links": [c.link for c in cs],
        "config_bandwidth": model.config.bandwidth,
        "object_id": model.object_id,
        "n_cloud": model.n_cloud,
        "extra": model.extra,
    }
    counts = np.array([len(c) for c in cs], np.int64)
    cat = lambda key, width: (  # noqa: E731
        np.concatenate([getattr(c, key) for c in cs]) if cs else np.zeros((0, width) if width else 0)
    )
    return {
        "header": np.array(json.dumps(header, sort_keys=True)),
        "contact_counts": counts,
        "contact_pose_pos": cat("pose_pos", 3),
        "contact_pose_quat": cat("pose_quat", 4),
        "contact_features": cat("features", 2),
        "contact_weights": cat("weights", 0),
        "contact_distance": cat("distance", 0),
        "contact_bandwidth": np.array([c.bandwidth for c in cs]).reshape(-1, 2),
        "config_ctrl": model.config.ctrl,
        "config_t": model.config.t,
        "config_weights": model.config.weights,
        "grip_pos": model.grip_pos,
        "grip_quat": model.grip_quat,
        "grip_ctrl": model.grip_ctrl,
        "approach": model.approach,
        "close_ctrl": model.close_ctrl,
    }


def model_from_arrays(a: Mapping[str, np.ndarray]) -> GraspModel:
    header = json.loads(str(a["header"]))
    if header.get("format") != "pipeline.gm.v1":
        raise ValueError(f"not a GM model file (format {header.get('format')!r})")
    ends = np.cumsum(a["contact_counts"])
    starts = ends - a["contact_counts"]
    contacts = [
        ContactModel(
            link=link,
            pose_pos=a["contact_pose_pos"][s:e],
            pose_quat=a["contact_pose_quat"][s:e],
            features=a["contact_features"][s:e],
            weights=a["contact_weights"][s:e],
            bandwidth=a["contact_bandwidth"][i],
            distance=a["contact_distance"][s:e],
        )
        for i, (link, s, e) in enumerate(zip(header["links"], starts, ends))
    ]
    config = ConfigModel(a["config_ctrl"], a["config_t"], a["config_weights"], float(header["config_bandwidth"]))
    return GraspModel(
        model_id=header["model_id"],
        grasp_type=header["grasp_type"],
        grasp_type_index=int(header["grasp_type_index"]),
        view=int(header["view"]),
        contacts=contacts,
        config=config,
        grip_pos=a["grip_pos"],
        grip_quat=a["grip_quat"],
        grip_ctrl=a["grip_ctrl"],
        approach=a["approach"],
        close_ctrl=a["close_ctrl"],
        object_id=header["object_id"],
        n_cloud=int(header["n_cloud"]),
        extra=header["extra"],
    )


def save_model(model: GraspModel, path: str | Path) -> Path:
    """Write a model as an .npz of plain arrays (atomically, sealed with its SHA-256; no pickle)."""
    from pipeline.core.formats import save_npz

    return save_npz(path, model_arrays(model))


def load_model(path: str | Path) -> GraspModel:
    """A model written by `save_model`, checked first (a corrupted file raises CorruptFileError, moved aside)."""
    from pipeline.core.formats import load_npz

    return model_from_arrays(load_npz(path))


def models_summary(models: Sequence[GraspModel]) -> pd.DataFrame:
    """One row per (model, link): grasp, view, link, number of contact points (0 = no model for that link)."""
    cols = ["model_id", "grasp_type", "grasp_type_index", "view", "link", "n_points", "has_model"]
    rows = []
    for m in models:
        n = {c.link: len(c) for c in m.contacts}
        rows += [
            (m.model_id, m.grasp_type, m.grasp_type_index, m.view, k, int(n.get(k, 0)), k in n) for k in CONTACT_LINKS
        ]
    return pd.DataFrame(rows, columns=cols)
