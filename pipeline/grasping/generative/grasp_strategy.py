"""A grasp type's strategy on a settled object: parameters -> waypoints (the scripted demonstrator, thesis 5.2.5).

`object_geometry` reads the object of a scene in its settled state (pose, body-frame bounding box, a ray caster);
`sample_params` draws a type's free parameters (`grasp_types.PARAMS`) uniformly in its ranges; `propose` turns
parameter rows into candidates -- a straight approach of 10 waypoints onto the grip and the closing targets, in the
layout of `pipeline.sim.candidates` -- and marks those that miss the object or reach the table invalid.  The
geometry of a candidate is described in `grasp_types.GraspType`.

Object conventions used by the strategies (docs/objects.md): object frame z up, base at z = 0, footprint centred in
x-y; side handles (mugs, jugs, teacups) point along +x; utensils stand handle down in a cup of water, so their flat
working end (blade) is what sticks out, thin along the object's y axis.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from pipeline.core import transforms as T
from pipeline.grasping.generative.grasp_types import PARAMS, GraspType
from pipeline.sim import hand as H
from pipeline.sim import rollout as R
from pipeline.sim import scenes as S

NWAYPOINTS = R.NWAYPOINTS


# ----------------------------------------------------------------------------------------------
# The object in its settled pose
# ----------------------------------------------------------------------------------------------
@dataclass
class ObjectGeometry:
    """The settled object: body pose (world), its bounding box in the body frame, and a ray caster."""

    pos: np.ndarray
    rot: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    model: mujoco.MjModel = field(repr=False)
    data: mujoco.MjData = field(repr=False)
    geoms: np.ndarray = field(repr=False)

    @property
    def quat(self) -> np.ndarray:
        return T.mat_to_quat(self.rot)

    def world(self, p_obj: np.ndarray) -> np.ndarray:
        return self.pos + np.asarray(p_obj, float) @ self.rot.T

    def first_hit(self, origins: np.ndarray, direction: np.ndarray) -> np.ndarray:
        """Distance along `direction` from each origin (N, 3) to the object's surface (inf if missed).

        Static geoms (table, cup) are skipped by `flg_static = 0`; a hit on anything but the object (the parked
        hand) counts as a miss."""
        out = np.full(len(origins), np.inf)
        gid = np.zeros(1, np.int32)
        vec = np.ascontiguousarray(direction, float)
        for i, o in enumerate(np.ascontiguousarray(origins, float)):
            d = mujoco.mj_ray(self.model, self.data, o, vec, None, 0, -1, gid)
            if d >= 0 and gid[0] in self._geomset:
                out[i] = d
        return out

    def __post_init__(self):
        self._geomset = set(int(g) for g in self.geoms)


def object_geometry(scene: S.Scene, state: np.ndarray) -> ObjectGeometry:
    """The object of `scene` in the (settled) `state`: pose, body-frame bounding box, ray caster."""
    m = scene.model
    d = mujoco.MjData(m)
    mujoco.mj_setState(m, d, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    mujoco.mj_kinematics(m, d)
    pos = d.xpos[scene.object_body].copy()
    rot = d.xmat[scene.object_body].reshape(3, 3).copy()
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)
    pts = []
    for g in scene.object_geoms:
        if int(m.geom_type[g]) == int(mujoco.mjtGeom.mjGEOM_MESH):  # the hull's vertices (its aabb is looser)
            mid = m.geom_dataid[g]
            local = m.mesh_vert[m.mesh_vertadr[mid] : m.mesh_vertadr[mid] + m.mesh_vertnum[mid]]
        else:
            local = m.geom_aabb[g, :3] + corners * m.geom_aabb[g, 3:]
        world = d.geom_xpos[g] + local @ d.geom_xmat[g].reshape(3, 3).T
        pts.append((world - pos) @ rot)
    pts = np.concatenate(pts)
    return ObjectGeometry(pos, rot, pts.min(axis=0), pts.max(axis=0), m, d, np.asarray(scene.object_geoms))


# ----------------------------------------------------------------------------------------------
# Strategy: parameters -> waypoints
# ----------------------------------------------------------------------------------------------
def sample_params(gt: GraspType, rng: np.random.Generator, n: int) -> np.ndarray:
    """(n, 7) free parameters in `PARAMS` order, uniform in the type's ranges (roll flipped by pi half the time
    when the type allows it)."""
    out = np.empty((n, len(PARAMS)))
    for j, name in enumerate(PARAMS):
        lo, hi = gt.range(name)
        out[:, j] = rng.uniform(lo, hi, n)
    if gt.flip:
        out[:, PARAMS.index("roll")] += math.pi * (rng.random(n) < 0.5)
    return out


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def propose(
    gt: GraspType,
    geo: ObjectGeometry,
    params: np.ndarray,
    *,
    back: float = 0.12,
    min_height: float = 0.01,
    min_clearance: float = 0.002,
    clearance=None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Candidates of grasp type `gt` on the settled object for parameter rows (K, 7).

    Returns (K, 10, 27) waypoints (a straight approach of `back` metres onto the grip, `candidates._approach`'s
    layout), (K, 20) closing targets, and a (K,) validity mask: False where the aim line misses the object, the
    palm's path dips below `min_height`, or the open hand at the first or the last waypoint reaches within
    `min_clearance` of the table, or the closed targets more than 1 cm below that (forward kinematics,
    `candidates.Clearance`; the executor flags any real table contact).
    """
    from pipeline.sim.candidates import Clearance

    clearance = clearance or Clearance()
    params = np.atleast_2d(np.asarray(params, float))
    k = len(params)
    az, el, height, depth, roll, pitch, shift, lateral, strength = params.T
    ro = geo.rot
    centre = (geo.lo + geo.hi) / 2
    extent = geo.hi - geo.lo
    # approach: u points from the object towards where the hand comes from; the hand moves along m = -u
    u_obj = np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], axis=-1)
    m = -_unit(u_obj @ ro.T)
    # base frame: z = m; x horizontal for side approaches; for top ones, along the object's x axis projected
    zw = np.array([0.0, 0, 1])
    ox = ro[:, 0] - (ro[:, 0] @ zw) * zw
    ox = ox / np.linalg.norm(ox)
    side = np.abs(m @ zw) < 0.9
    ref = np.where(side[:, None], zw, ox)
    xb = _unit(np.cross(m, ref))
    if gt.approach == "top":  # x_b := object x projected, so roll 0 = fingers along the object's x axis
        xb = _unit(np.cross(np.cross(m, ox), m))
    yb = np.cross(m, xb)
    # aim point (object frame) and, for aligned top grasps, the horizontal axis the closing axis should follow
    aim = np.repeat(centre[None], k, 0)
    thin = np.repeat((np.array([1.0, 0, 0]) if extent[0] < extent[1] else np.array([0, 1.0, 0]))[None], k, 0)
    if gt.aim in ("axis", "handle"):
        aim[:, 2] = geo.lo[2] + height * extent[2]
        if gt.aim == "handle":
            aim[:, 1] = centre[1]
            aim[:, 0] = geo.hi[0] - 0.01  # the handle is the object's +x extreme; aim at its bar, not its edge
    elif gt.aim == "top":
        aim[:, 2] = geo.hi[2]
    elif gt.aim == "rim":
        radial = np.stack([np.cos(az), np.sin(az), np.zeros(k)], axis=-1)
        # the rim point where the object's top meets the wall (the box's inscribed ellipse), 3 mm inside it
        aim[:, :2] = centre[:2] + radial[:, :2] * (extent[:2] / 2 - 0.003)
        aim[:, 2] = geo.hi[2]
        thin = radial
    aim_w = geo.world(aim)
    thin_w = _unit(thin @ ro.T)
    # pitch about the grasp y axis: -pi/2 turns the fingers to point along the motion, the palm sideways
    cp, sp = np.cos(pitch), np.sin(pitch)
    ry = np.zeros((k, 3, 3))
    ry[:, 0, 0], ry[:, 0, 2], ry[:, 1, 1], ry[:, 2, 0], ry[:, 2, 2] = cp, sp, 1.0, -sp, cp
    if gt.align is not None and gt.approach == "top":
        a = gt.closing_axis if gt.align == "pinch" else np.array([1.0, 0, 0])
        a = ry @ a  # the axis in the rolled base frame (x_b, y_b, m)
        theta_t = np.arctan2(np.einsum("ki,ki->k", thin_w, yb), np.einsum("ki,ki->k", thin_w, xb))
        roll = roll + theta_t - np.arctan2(a[:, 1], a[:, 0])
    x = np.cos(roll)[:, None] * xb + np.sin(roll)[:, None] * yb
    y = np.cross(m, x)
    rot = np.stack([x, y, m], axis=-1) @ ry  # columns: grasp x, y, z in the world
    # first object surface along the aim line: a tube of parallel rays
    ring = np.array([[0, 0]] + [[math.cos(t), math.sin(t)] for t in np.linspace(0, 2 * math.pi, 8, endpoint=False)])
    start = 0.4
    hits = np.empty(k)
    for i in range(k):
        offs = gt.tube * (ring[:, :1] * xb[i] + ring[:, 1:] * yb[i])
        origins = aim_w[i] - m[i] * start + offs
        hits[i] = geo.first_hit(origins, m[i]).min()
    valid = np.isfinite(hits)
    hits = np.where(valid, hits, start)
    target = aim_w - m * start + m * (hits + depth)[:, None]
    tcp = np.repeat(gt.tcp[None], k, 0)
    tcp[:, 0] += shift
    tcp[:, 1] += lateral
    grip = target - np.einsum("kij,kj->ki", rot, tcp)  # grasp-frame origin (palm centre) at the grip
    a = np.linspace(0.0, 1.0, NWAYPOINTS)[None, :, None]
    palm = grip[:, None] - m[:, None] * back * (1 - a)
    pos, quat = H.wrist_from_palm(palm, np.repeat(rot[:, None], NWAYPOINTS, 1))
    blend = np.minimum(np.arange(NWAYPOINTS) / 6.0, 1.0)[None, :, None]  # open -> preshape far from the object
    ctrl = (1 - blend) * H.OPEN + blend * gt.preshape
    wps = H.waypoint(pos, quat, np.broadcast_to(ctrl, (k, NWAYPOINTS, H.NCTRL)))
    lim = H.ctrl_range()
    close = np.clip(gt.preshape + strength[:, None] * (gt.closed - gt.preshape), lim[:, 0], lim[:, 1])
    valid &= palm[..., 2].min(axis=1) >= min_height
    for i in np.flatnonzero(valid):
        shut = wps[i, -1].copy()
        shut[H.CTRL] = close[i]
        # the closed targets are only reached where no object stops the fingers: allow them 1 cm into the table
        low = min(clearance(wps[i, 0]), clearance(wps[i, -1]), clearance(shut) + 0.01)
        valid[i] = low >= min_clearance
    return wps, close, valid
