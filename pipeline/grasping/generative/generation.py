"""Grasp generation with GM (thesis Section 5.2.4, Eq. 5.8) and the two-stage selection of 5.2.5, batched over all
candidates.  The query densities it searches are those of the transfer to the new cloud (5.2.3, Eq. 5.7:
`pipeline.grasping.generative.transfer`); the objective it maximises and its collision field are
`pipeline.grasping.generative.objective` (Eq. 5.8).

What a stage calls, for a scene's reference cloud (world frame, the table top at z = 0):

    cloud = surface.surface_features(points, eye=eye)
    cand = generate(models, cloud, np.random.default_rng(seed), params=GMParams(), n_select=100)
    table = candidates_table(scene_id, cand)           # CANDIDATE_SCHEMA columns + GM's (GM_CANDIDATE_SCHEMA)

`generate` returns every candidate that survives both prunings (about 1 % of the seeds), ranked by log-likelihood,
with the 10 x 27 waypoints of `pipeline.sim.candidates` and the closing targets; `selection_stage` says which
were chosen by the 5.2.5 selection ("global" or "type"; "" = not chosen, kept for analysis).
The selection skips candidates whose hand dips `table_drop` below the table (the objective's check) and, with
`table_check` "path", those whose hand comes below `table_clearance` anywhere along the executed path, fingers
and closing included (`pipeline.grasping.generative.support`; 5.5 ignores grasps that touch the table).

During annealing each candidate keeps its `neighbour_list` nearest query kernels per link (Eq. 5.7's look-ups,
`transfer.QueryDensities`) and refreshes them every `neighbour_refresh` steps (a Verlet list): moves are small, so the
sum over the list equals the sum over the tree to within the kernels that drift in between refreshes; the listed
kernels are gathered once per refresh (`QueryDensities.gather`). The seeds' look-ups are the first lists of the
candidates that survive the first pruning.  Seeds and proposals are evaluated in stages with likelihood bounds
(`pipeline.grasping.generative.staged`): work whose result cannot change a pruning or a Metropolis decision is
skipped, so the candidates are those of evaluating everything.

Generation (Eq. 5.8): seeds draw (model, link, link pose ~ Q, configuration ~ C); the wrist pose puts the link on
its pose (link pose x inverse of the link's forward kinematics at those joints); `objective.Objective` scores them.
Simulated annealing: temperature linear 1 -> 0.1 over both phases, Metropolis, perturbations temperature x 2 mm,
rotations (about the palm centre) of concentration 1000 / T^2, finger joints T x bandwidth; the two prunings keep
the top 10 % after seeding and after the first phase.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
import pyarrow as pa

from pipeline.core import transforms as T
from pipeline.core.transforms import normalise, quat_rotate, rot_to_quat, rotvec_to_quat
from pipeline.grasping.generative import jit as JT
from pipeline.grasping.generative import staged
from pipeline.grasping.generative import support as SP
from pipeline.grasping.generative.hand_geometry import HandGeometry, hand_geometry
from pipeline.grasping.generative.model import DEFAULT_PARAMS, FINGER_CTRL, GRASP_TYPES, GMParams, GraspModel
from pipeline.grasping.generative.objective import CollisionField, Objective
from pipeline.grasping.generative.surface import SurfaceCloud
from pipeline.grasping.generative.transfer import QueryDensities, build_query_densities
from pipeline.sim import candidates as K
from pipeline.sim import hand as H

NW = K.NWAYPOINTS

GM_CANDIDATE_SCHEMA = pa.schema(
    list(K.CANDIDATE_SCHEMA)
    + [
        pa.field("grasp_type_index", pa.int32()),
        pa.field("model_id", pa.string()),
        pa.field("rank", pa.int32()),
        pa.field("ll_contact", pa.float64()),
        pa.field("ll_config", pa.float64()),
        pa.field("ll_collision", pa.float64()),
        pa.field("selection_stage", pa.string()),  # "global" | "type" | "" (5.2.5's two-stage selection)
    ]
)


class Timer:
    """Accumulated wall time per phase (summed over worker threads)."""

    def __init__(self):
        self.s: dict[str, float] = {}
        self._lock = threading.Lock()

    @contextmanager
    def __call__(self, name: str):
        t = time.perf_counter()
        try:
            yield
        finally:
            with self._lock:
                self.s[name] = self.s.get(name, 0.0) + time.perf_counter() - t


# ----------------------------------------------------------------------------------------------
# Generation
# ----------------------------------------------------------------------------------------------
@dataclass
class State:
    model: np.ndarray
    pos: np.ndarray
    quat: np.ndarray
    ctrl: np.ndarray
    near: np.ndarray  # nearest configuration kernel
    parts: np.ndarray | None = None
    low: np.ndarray | None = None
    lists: list | None = None
    kern: tuple | None = None  # the lists' kernels (`QueryDensities.gather`), between refreshes

    @property
    def ll(self) -> np.ndarray:
        return self.parts.sum(axis=1)

    def take(self, idx: np.ndarray) -> State:
        """The candidates `idx` (neighbour lists included)."""
        return State(
            self.model[idx],
            self.pos[idx],
            self.quat[idx],
            self.ctrl[idx],
            self.near[idx],
            None if self.parts is None else self.parts[idx],
            None if self.low is None else self.low[idx],
            None if self.lists is None else [x[idx] for x in self.lists],
            None if self.kern is None else tuple(x[idx] for x in self.kern),
        )


def _chunks(n: int, size: int):
    for lo in range(0, n, size):
        yield slice(lo, min(lo + size, n))


def _evaluate(obj: Objective, s: State, lists: bool, k: int | None = None) -> None:
    """Fill s.parts / s.low / s.near (and the neighbour lists when `lists`) by fresh k-d tree look-ups."""
    s.parts, s.near, ls, s.low = obj.batch(s.model, s.pos, s.quat, s.ctrl, s.near, None, k)
    s.lists = ls if lists else None
    s.kern = None


def seed(
    models, dens: QueryDensities, geometry: HandGeometry, n: int, rng: np.random.Generator, params: GMParams
) -> State:
    """Seeds (notes): a model, one of its links, a link pose ~ Q, a configuration ~ C; the wrist pose puts the link
    on that pose: T_wrist = T_link x FK_link(h)^-1."""
    n_models = len(models)
    model = np.sort(rng.integers(n_models, size=n))  # grouped by model: k-d tree look-ups run twice as fast
    # one of the model's links, uniformly
    has = dens.has[model]
    nlinks = has.sum(axis=1)
    ok = nlinks > 0
    model, has, nlinks = model[ok], has[ok], nlinks[ok]
    pick = (rng.random(len(model)) * nlinks).astype(int)
    li = np.argmax(np.cumsum(has, axis=1) > pick[:, None], axis=1)
    # configuration ~ C: a kernel by weight, then Gaussian noise on the finger joints
    kc = models[0].config.ctrl.shape[0]
    cw = np.cumsum(np.stack([m.config.weights for m in models]), axis=1)
    cw = (cw / cw[:, -1:] + np.arange(n_models)[:, None]).ravel()  # rows offset by model: one search
    g = np.clip(np.searchsorted(cw, model + rng.random(len(model))) - model * kc, 0, kc - 1)
    ctrl = np.stack([m.config.ctrl for m in models])[model, g].copy()
    ctrl[:, FINGER_CTRL] += rng.normal(0, params.config_bandwidth, (len(model), int(FINGER_CTRL.sum())))
    rng_ = H.ctrl_range()
    ctrl = np.clip(ctrl, rng_[:, 0], rng_[:, 1])
    lpos, lquat = np.empty((len(model), 3)), np.empty((len(model), 4))
    for i in range(len(dens.links)):
        sel = np.flatnonzero(li == i)
        if len(sel):
            lpos[sel], lquat[sel] = dens.sample(i, model[sel], rng)
    # link pose in the wrist frame at those joints, then the wrist pose
    body = np.array([dens.links[i].body for i in range(len(dens.links))])[li]
    fpos, fquat = np.empty((len(model), 3)), np.empty((len(model), 4))
    for sl in _chunks(len(model), 4096):
        if params.kernels == "jit":
            xp, xm = JT.hand_fk(geometry, np.zeros((1, 3)), np.array([[1.0, 0, 0, 0]]), ctrl[sl])
        else:
            xp, xm = geometry.fk(np.zeros((1, 3)), np.array([[1.0, 0, 0, 0]]), H.ctrl_to_joints(ctrl[sl]))
        r = np.arange(sl.stop - sl.start)
        fpos[sl], fquat[sl] = xp[r, body[sl]], rot_to_quat(xm[r, body[sl]])
    quat = normalise(T.quat_mul(lquat, T.quat_conj(fquat)))
    pos = lpos - quat_rotate(quat, fpos)
    return State(model, pos, quat, ctrl, g)


def _anneal(obj: Objective, s: State, temps: np.ndarray, rng: np.random.Generator, params: GMParams, timer) -> None:
    """Simulated annealing (Metropolis) over the temperatures `temps`, in place."""
    palm = H.palm_offset()[0]
    lo_hi = H.ctrl_range()
    nf = int(FINGER_CTRL.sum())
    n = len(s.model)
    for step, temp in enumerate(temps):
        if step % params.neighbour_refresh == 0 and not (step == 0 and s.lists is not None):
            _evaluate(obj, s, lists=True, k=params.neighbour_list)
        if s.kern is None:
            with timer("density"):
                s.kern = obj.gather(s.lists)
        with timer("anneal_moves"):
            dq = rotvec_to_quat(rng.normal(0, 2 * temp / np.sqrt(params.step_rotation_concentration), (n, 3)))
            centre = s.pos + quat_rotate(s.quat, palm)
            quat = normalise(T.quat_mul(dq, s.quat))
            pos = centre + quat_rotate(dq, s.pos - centre) + rng.normal(0, params.step_translation * temp, (n, 3))
            ctrl = s.ctrl.copy()
            ctrl[:, FINGER_CTRL] += rng.normal(0, params.step_joints * temp, (n, nf))
            ctrl = np.clip(ctrl, lo_hi[:, 0], lo_hi[:, 1])
        u = rng.random(n)  # Metropolis's draw, before the evaluation it may spare (`staged`)
        ll_old = s.ll
        parts, near, low = staged.anneal_step(obj, s.model, pos, quat, ctrl, s.near, s.kern, ll_old, u, temp)
        with timer("anneal_moves"):
            d = parts.sum(axis=1) - ll_old
            done = ~np.isnan(d)
            d = np.where(done, d, -np.inf)
            acc = done & ((d >= 0) | (u < np.exp(np.minimum(d, 0) / temp)))
            s.pos[acc], s.quat[acc], s.ctrl[acc], s.near[acc] = pos[acc], quat[acc], ctrl[acc], near[acc]
            s.parts[acc], s.low[acc] = parts[acc], low[acc]


def _prune(s: State, fraction: float) -> State:
    """The top `fraction` by log-likelihood, kept grouped by model (the look-ups' locality)."""
    keep = max(1, int(round(len(s.model) * fraction)))
    top = np.argsort(-s.ll, kind="stable")[:keep]
    return s.take(top[np.lexsort((top, s.model[top]))])


def select_two_stage(
    ll: np.ndarray,
    types: np.ndarray,
    n_select: int,
    n_types: int = 10,
    global_fraction: float = 0.5,
    eligible: np.ndarray | None = None,
) -> np.ndarray:
    """5.2.5's two-stage selection: labels per candidate, "global" for the top `global_fraction` of `n_select` by
    log-likelihood regardless of type, "type" for the rest spread evenly over the `n_types` grasp types (the best
    remaining of each type in turn; a type without candidates leaves its share to the others), "" otherwise."""
    ll = np.asarray(ll, float)
    types = np.asarray(types, int)
    elig = np.ones(len(ll), bool) if eligible is None else np.asarray(eligible, bool)
    order = np.flatnonzero(elig)[np.argsort(-ll[elig], kind="stable")]
    out = np.full(len(ll), "", dtype=object)
    n_global = min(int(round(n_select * global_fraction)), len(order))
    out[order[:n_global]] = "global"
    rest = order[n_global:]
    queues = [list(rest[types[rest] == t]) for t in range(n_types)]
    need = min(n_select - n_global, len(rest))
    while need > 0:
        progressed = False
        for q in queues:
            if q and need > 0:
                out[q.pop(0)] = "type"
                need -= 1
                progressed = True
        if not progressed:
            break
    return out.astype(str)


def waypoints_for(models: Sequence[GraspModel], s: State, params: GMParams) -> tuple[np.ndarray, np.ndarray]:
    """(n, 10, 27) waypoints: each model's demonstrated approach moved rigidly onto the new grip, with its finger
    targets along the approach, and (n, 20) closing targets (`closing_targets`).  `grip_waypoint` = "grip"
    (default) puts the configuration itself on the last waypoint (the notes' layout); "approach" keeps the
    demonstrated pre-grasp there, so the hand arrives as the demonstrator's did and the closing brings the fingers
    onto the object."""
    n = len(s.model)
    w = np.empty((n, NW, H.NWAYPOINT))
    close = np.empty((n, H.NCTRL))
    for m in np.unique(s.model):
        sel = np.flatnonzero(s.model == m)
        mod = models[m]
        rel_pos, rel_quat = mod.approach_relative()
        ctrl = mod.approach[:, H.CTRL]
        if len(rel_pos) != NW:  # resample the demonstrated approach to 10 waypoints
            src = np.linspace(0, len(rel_pos) - 1, NW)
            i0 = np.minimum(np.floor(src).astype(int), len(rel_pos) - 2)
            a = (src - i0)[:, None]
            rel_pos = (1 - a) * rel_pos[i0] + a * rel_pos[i0 + 1]
            q1 = rel_quat[i0 + 1] * np.sign(np.sum(rel_quat[i0] * rel_quat[i0 + 1], axis=1, keepdims=True))
            rel_quat = normalise((1 - a) * rel_quat[i0] + a * q1)
            ctrl = (1 - a) * ctrl[i0] + a * ctrl[i0 + 1]
        q = s.quat[sel][:, None]
        w[sel, :, H.POS] = s.pos[sel][:, None] + quat_rotate(q, rel_pos[None])
        w[sel, :, H.QUAT] = normalise(T.quat_mul(np.broadcast_to(q, (len(sel), NW, 4)), rel_quat[None]))
        w[sel, :, H.CTRL] = ctrl[None]
        if params.grip_waypoint == "grip":
            w[sel, -1, H.CTRL] = s.ctrl[sel]
        close[sel] = closing_targets(mod, s.ctrl[sel], params)
    return w, close


#: `squeeze_joints` values: which joints the closing squeezes (`closing_targets`).
SQUEEZE_JOINTS = ("approach", "closing")


def closing_targets(mod: GraspModel, ctrl: np.ndarray, params: GMParams) -> np.ndarray:
    """(n, 20) closing targets of configurations `ctrl` (n, 20) under model `mod`: each squeezed joint moves
    `squeeze_rad` further in its demonstrated closing direction, so the position servos press with their capped
    force wherever the fingers meet the new object (the notes' extra closing waypoint after the grip; the
    demonstration's own servo error would squeeze a new object barely at all).  `squeeze_joints` = "closing"
    squeezes the joints the demonstrator's closing moved (grip waypoint -> closing targets), so a finger it
    pre-shaped on the approach and held while closing -- the hooked index of a rim or lateral pinch -- stays where
    it is; "approach" every joint moved since the approach's start (wraps: the same joints)."""
    if params.squeeze_joints not in SQUEEZE_JOINTS:
        raise ValueError(f"grasping.gm.squeeze_joints {params.squeeze_joints!r}: one of {SQUEEZE_JOINTS}")
    lo_hi = H.ctrl_range()
    start = mod.approach[0 if params.squeeze_joints == "approach" else -1, H.CTRL]
    travel = mod.close_ctrl - start
    direction = np.where(np.abs(travel) > params.squeeze_min_travel, np.sign(travel), 0.0)
    return np.clip(np.asarray(ctrl, float) + params.squeeze_rad * direction[None], lo_hi[:, 0], lo_hi[:, 1])


def path_clearance(geometry: HandGeometry, waypoints: np.ndarray, close: np.ndarray, params: GMParams) -> np.ndarray:
    """(n,) the hand's lowest height above the table along each candidate's path (`support`) when `table_check` is
    "path" (candidates below `table_clearance` leave the selection); inf when it is "grip"."""
    if params.table_check not in SP.TABLE_CHECKS:
        raise ValueError(f"grasping.gm.table_check {params.table_check!r}: one of {SP.TABLE_CHECKS}")
    if params.table_check == "grip":
        return np.full(len(waypoints), np.inf)
    return SP.support_clearance(geometry, waypoints, close, jit=params.kernels == "jit")


def selectable(below_table: np.ndarray, clearance: np.ndarray, params: GMParams) -> np.ndarray:
    """(n,) which candidates the 5.2.5 selection may choose: not `table_drop` below the table, and the whole path
    at least `table_clearance` above it (`path_clearance`)."""
    return ~np.asarray(below_table, bool) & (np.asarray(clearance) >= params.table_clearance)


@dataclass
class Generated:
    """Ranked candidates (rank 0 = most likely) and what produced them."""

    waypoints: np.ndarray  # (n, 10, 27)
    close_ctrl: np.ndarray  # (n, 20)
    grasp_type: np.ndarray  # (n,) str
    grasp_type_index: np.ndarray  # (n,) int
    model_id: np.ndarray  # (n,) str
    rank: np.ndarray  # (n,)
    log_likelihood: np.ndarray
    ll_contact: np.ndarray
    ll_config: np.ndarray
    ll_collision: np.ndarray
    selection_stage: np.ndarray  # (n,) "global" | "type" | ""
    below_table: np.ndarray  # (n,) dropped from the selection: the hand dips below the table
    path_clearance: np.ndarray  # (n,) m, the hand's lowest height over its whole path (inf: not checked)
    timings: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.rank)

    def as_dict(self) -> dict[str, np.ndarray]:
        return {k: getattr(self, k) for k in self.__dataclass_fields__ if k != "timings"}


def generate(
    models: Sequence[GraspModel],
    cloud: SurfaceCloud,
    rng: np.random.Generator,
    params: GMParams = DEFAULT_PARAMS,
    n_select: int | None = None,
    geometry: HandGeometry | None = None,
) -> Generated:
    """Ranked GM candidates for one cloud (module docstring).  `n_select` candidates get a 5.2.5 selection stage
    (default: all survivors, half of them "global")."""
    if not models:
        raise ValueError("GM generation needs at least one model")
    geometry = geometry or hand_geometry()
    timer = Timer()
    t0 = time.perf_counter()
    with timer("query_density"):
        dens = build_query_densities(models, cloud, rng, params, geometry)
    with timer("collision_field"):
        field_ = CollisionField(cloud, params)
    obj = Objective(models, dens, field_, geometry, params, timer)
    with timer("seeding"):
        s = seed(models, dens, geometry, params.n_seeds, rng, params)
    inner = Timer()
    obj.timer = inner
    keep = max(1, int(round(len(s.model) * params.prune_fraction)))  # `_prune`'s count
    s.parts, s.near, ls, s.low = staged.evaluate_seeds(obj, s.model, s.pos, s.quat, s.ctrl, s.near, keep,
                                                       params.density_neighbours)  # fmt: skip
    s.lists = ls if params.neighbour_list == params.density_neighbours else None  # lists reused by phase 1
    timer.s["seed_evaluation"] = sum(inner.s.values())
    for k_, v in inner.s.items():
        timer.s["seed_" + k_] = v
    a1, a2 = params.anneal_steps
    temps = np.linspace(params.temperature[0], params.temperature[1], max(a1 + a2, 1))
    s = _prune(s, params.prune_fraction)
    anneal = Timer()
    obj.timer = anneal
    _anneal(obj, s, temps[:a1], rng, params, anneal)
    s = _prune(s, params.prune_fraction)
    _anneal(obj, s, temps[a1 : a1 + a2], rng, params, anneal)
    obj.close()
    for k_, v in anneal.s.items():
        timer.s["anneal_" + k_] = v
    with timer("selection"):
        order = np.argsort(-s.ll, kind="stable")
        s = s.take(order)
        w, close = waypoints_for(models, s, params)
        types = np.array([models[m].grasp_type_index for m in s.model])
        clearance = path_clearance(geometry, w, close, params)
        stage = select_two_stage(
            s.ll, types, n_select or len(s.model), params.n_types, params.global_fraction,
            eligible=selectable(s.low, clearance, params),
        )  # fmt: skip
    timer.s["total"] = time.perf_counter() - t0
    return Generated(
        waypoints=w,
        close_ctrl=close,
        grasp_type=np.array([models[m].grasp_type for m in s.model]),
        grasp_type_index=types.astype(np.int32),
        model_id=np.array([models[m].model_id for m in s.model]),
        rank=np.arange(len(s.model), dtype=np.int32),
        log_likelihood=s.ll,
        ll_contact=s.parts[:, 0],
        ll_config=s.parts[:, 1],
        ll_collision=s.parts[:, 2],
        selection_stage=stage,
        below_table=s.low,
        path_clearance=clearance,
        timings=timer.s,
    )


def candidates_table(scene_id: str, g: Generated, view: np.ndarray | None = None, selected_only: bool = False):
    """A GM_CANDIDATE_SCHEMA table (the random source's columns + GM's) of generated candidates."""
    keep = np.flatnonzero(g.selection_stage != "") if selected_only else np.arange(len(g))
    n = len(keep)
    return pd.DataFrame(
        {
            "scene_id": scene_id,
            "candidate_id": np.arange(n, dtype=np.int32),
            "source": "gm",
            "grasp_type": g.grasp_type[keep],
            "view": np.zeros(n, np.int32) if view is None else np.asarray(view, np.int32)[keep],
            "waypoints": list(g.waypoints[keep].reshape(n, -1)),
            "close_ctrl": list(g.close_ctrl[keep]),
            "log_likelihood": g.log_likelihood[keep],
            "grasp_type_index": g.grasp_type_index[keep],
            "model_id": g.model_id[keep],
            "rank": g.rank[keep],
            "ll_contact": g.ll_contact[keep],
            "ll_config": g.ll_config[keep],
            "ll_collision": g.ll_collision[keep],
            "selection_stage": g.selection_stage[keep],
        }
    )


__all__ = [
    "GM_CANDIDATE_SCHEMA",
    "GRASP_TYPES",
    "Generated",
    "candidates_table",
    "closing_targets",
    "path_clearance",
    "selectable",
    "generate",
    "select_two_stage",
]
