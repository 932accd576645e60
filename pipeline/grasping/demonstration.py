"""The scripted demonstrator: ten named grasp types, each found in simulation, recorded as a human demonstration.

Thesis Section 5.2.1: "during the demonstration of a grasp, the final hand pose, along with the object's model, is
recorded"; Section 5.2.2: "the configurations of the hand ... [are] saved at a number of points along the
trajectory"; Section 5.2.5: GM "was trained with ten example grasps, as shown in Figure 5.3. For each grasp, seven
views of the considered object were acquired", 70 (grasp, view) models in all.  The thesis's ten grasps were
demonstrated by a person on a real hand; here (docs/architecture.md sections 2.2 item 3 and 6.6) a scripted demonstrator finds them in the
simulator the rest of Part II uses:

1. `GRASP_TYPES` is THE list of grasp types of the pipeline (index 0-9): each a parameterised strategy -- a preshape
   of the 20 actuator targets for the approach, the closing targets, how the hand approaches the object (from the
   side or from above, aimed at the object's axis, its top, its handle or its rim), ranges for its free
   parameters (`PARAMS`: approach azimuth/elevation relative to the object, height on the object, depth/standoff,
   wrist roll, offsets along and across the fingers, closing strength), the hand links that must (and must not)
   touch the object for the grasp to be of this type, and the object sizes it suits.
2. `search` samples those parameters in batches on training objects of suitable classes, executes them with the
   existing open-loop executor (`pipeline.sim.rollout`), and keeps the successful grasp that is most stable: the
   smallest object motion while the hand closes (`push`) and in the hand from the grip to the end of the hold
   (`slip`), with no table contact, no hand-object contact at the first waypoint and the type's contacts at the
   grip.  Budgeted (`DemoConfig.max_tries` executed grasps per type); a type without a qualifying grasp is
   recorded as such (`found = False`), never faked.  Deterministic for a seed.
3. `demonstrate` records each found grasp "as a human demonstration would be" (`DEMO_SCHEMA`): the scene (a full
   `scenes.SCENE_SCHEMA` row, so the scene can be rebuilt), the object's settled pose (before the grasp) and its pose
   at the grip, the 10 commanded waypoints + closing targets, and the hand as the simulator actually had it -- wrist
   pose and the 24 joint angles at each waypoint of the approach and at the grip after closing (not the commanded
   targets: contacts and the passive J0 joints keep the real joints away from them, and the generative model's
   contact models, Eq. 5.3-5.4, need the real link poses) -- and the hand-object contacts at the grip.
4. `render_views` renders 7 views of each demonstrated scene (5.2.5) in the object's settled pose with the
   simulated depth sensor (`pipeline.sim.camera`): object clouds in the world frame with their camera poses
   (`DEMO_VIEW_SCHEMA`), the data the generative model learns its 70 models from.
5. `figure_demonstrations` (Figure 5.3: object, final hand pose, the contact points of each link in colour) and
   `write_mcap` (hand frames along each demonstration, for Foxglove).

Object conventions used by the strategies (docs/objects.md): object frame z up, base at z = 0, footprint centred in
x-y; side handles (mugs, jugs, teacups) point along +x; utensils stand handle down in a cup of water, so their flat
working end (blade) is what sticks out, thin along the object's y axis.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import pandas as pd
import pyarrow as pa

from pipeline.core import transforms as T
from pipeline.sim import hand as H
from pipeline.sim import rollout as R
from pipeline.sim import scenes as S
from pipeline.sim.sensors import HAND_OBJECT

NWAYPOINTS = R.NWAYPOINTS
NJOINTS = len(H.JOINTS)
#: Parameters every strategy samples (one row per candidate in `sample_params`), in this order.
PARAMS = ("azimuth", "elevation", "height", "depth", "roll", "pitch", "shift", "lateral", "strength")


def _shape(**targets: float) -> np.ndarray:
    """20 actuator targets from `hand.ACTUATORS` names (the rest 0)."""
    out = np.zeros(H.NCTRL)
    for name, value in targets.items():
        out[H.ACTUATORS.index(name)] = value
    return out


# Link groups for `GraspType.requires` (hand body names without the robot0: prefix).
_THUMB = ("thproximal", "thmiddle", "thdistal")
_FINGERS = tuple(f + p for f in ("ff", "mf", "rf", "lf") for p in ("proximal", "middle", "distal"))
# Fist of the three fingers that take no part in a grasp: flexed out of the way of the object.
_FIST = dict(MFJ2=1.4, MFJ1=1.3, RFJ2=1.4, RFJ1=1.3, LFJ2=1.4, LFJ1=1.3)


@dataclass(frozen=True)
class GraspType:
    """One demonstrated grasp type: a parameterised strategy (thesis Figure 5.3, Section 5.2.5).

    Geometry of a candidate (all in the grasp frame of `hand.palm_offset`: x along the fingers, z out of the palm,
    y towards the little finger):
    - motion: the hand comes in a straight line along `m = -u`, u the unit vector of (azimuth, elevation) in the
      object frame (elevation 90 deg = from straight above); the palm faces along m.
    - roll: about m; 0 is "fingers horizontal, little finger down" for side approaches; for top approaches 0 is
      "fingers along the object's x axis", or, for an aligned type, the angle that puts its `align` axis (the
      thumb-fingers closing axis, or the fingers) along the object's thinner horizontal axis (the rim's radial
      direction for rim grasps).  `pitch` then turns the hand about its y axis (unused by the ten types: 0).
    - aim: `axis` (the vertical axis through the object's box centre, at `height` x the object's height), `top`
      (the same axis, from above), `handle` (1 cm inside the object's +x extreme, where side handles are, at
      `height` or from above), `rim` (the top edge, at the azimuth).  A tube of rays of radius `tube` along the
      aim line finds the first object surface (the table and the cup are ignored); the type's tool point `tcp`
      (the palm centre for palm grasps, the centroid of the pinching links for pinches) goes `depth` past that
      surface (negative: a standoff), offset by `shift` along the fingers (so a power grasp's fingers wrap past
      the object's middle) and `lateral` across the palm.
    - fingers: from `OPEN` at waypoint 0 to `preshape` by waypoint 6, then the closing targets
      `preshape + strength (closed - preshape)`, clipped to the control ranges.
    """

    index: int
    name: str
    classes: tuple[str, ...]  # suitable training classes, in the order the demonstrator tries them
    description: str
    approach: str  # "side" or "top"
    aim: str  # "axis", "top", "handle" or "rim"
    preshape: np.ndarray = field(repr=False)
    closed: np.ndarray = field(repr=False)
    tcp_links: tuple[str, ...] = ()  # links whose centroid at the preshape is the tool point; () = the palm centre
    align: str | None = None  # "pinch" (thumb-fingers axis), "fingers" (x) or None (roll is absolute)
    flip: bool = True  # roll also tried half a turn round (either side of a symmetric object)
    tube: float = 0.012
    ranges: Mapping[str, tuple[float, float]] = field(default_factory=dict, repr=False)
    # the grasp as intended: at the grip, at least one contact on a link of each group, none on `forbids`
    requires: tuple[tuple[str, ...], ...] = ()
    forbids: tuple[str, ...] = ()
    # object sizes the strategy suits (m; catalogue dims): "height" (z), "width" (larger of x, y), "thin" (smaller)
    fits: Mapping[str, tuple[float, float]] = field(default_factory=dict, repr=False)

    def grip_matches(self, links: Sequence[str]) -> bool:
        """Whether the links touching the object at the grip make this type's grasp (`requires`, `forbids`)."""
        got = set(links)
        return all(got & set(group) for group in self.requires) and not (got & set(self.forbids))

    def suits(self, dims: Sequence[float]) -> bool:
        """Whether an object of bounding-box extents (x, y, z) suits the strategy (`fits`)."""
        dx, dy, dz = (float(v) for v in dims)
        size = {"height": dz, "width": max(dx, dy), "thin": min(dx, dy)}
        return all(lo <= size[k] <= hi for k, (lo, hi) in self.fits.items())

    def range(self, name: str) -> tuple[float, float]:
        return tuple(self.ranges.get(name, _DEFAULT_RANGES[self.approach][name]))

    @property
    def tcp(self) -> np.ndarray:
        return _tool_point(self.preshape, self.tcp_links)

    @property
    def closing_axis(self) -> np.ndarray:
        """Unit vector (grasp frame) from the fingers' pinching links to the thumb's, at the preshape."""
        return _closing_axis(self.preshape, self.tcp_links)


_DEG = math.pi / 180
_DEFAULT_RANGES = {
    "side": {
        "azimuth": (-math.pi, math.pi),
        "elevation": (0.0, 20 * _DEG),
        "height": (0.3, 0.6),
        "depth": (-0.01, 0.0),
        "roll": (-0.2, 0.2),
        "pitch": (0.0, 0.0),
        "shift": (0.015, 0.045),
        "lateral": (0.0, 0.0),
        "strength": (0.9, 1.1),
    },
    "top": {
        "azimuth": (-math.pi, math.pi),
        "elevation": (75 * _DEG, 90 * _DEG),
        "height": (1.0, 1.0),
        "depth": (-0.01, 0.0),
        "roll": (-0.2, 0.2),
        "pitch": (0.0, 0.0),
        "shift": (0.0, 0.0),
        "lateral": (0.0, 0.0),
        "strength": (0.9, 1.1),
    },
}


_HALF_PI = math.pi / 2
# Preshapes of the strategies (actuator targets, `hand.ACTUATORS` names); the power ones are `hand.OPEN`/`CLOSED`.
# Thumb-index pinch: middle, ring and little fingers stay straight in the palm's plane, above the object.
_TI_OPEN = _shape(FFJ2=0.25, THJ4=0.9, THJ3=1.1, THJ0=-0.1)
_TI_CLOSED = _shape(FFJ2=1.0, FFJ1=0.8, THJ4=1.0, THJ3=1.2, THJ2=0.2, THJ1=0.5, THJ0=-0.5)
# Lateral (key) pinch: index curled, the others in a fist; the thumb pad swings onto the index's radial side
# (found by a forward-kinematics scan: THJ4 0.75, THJ3 0.8 puts the pad on the middle phalanx; 1.0 squeezes).
_KEY_OPEN = _shape(FFJ2=1.2, FFJ1=1.0, THJ4=0.75, THJ3=0.3, **_FIST)
_KEY_CLOSED = _shape(FFJ2=1.2, FFJ1=1.0, THJ4=0.75, THJ3=1.0, THJ1=0.1, **_FIST)
# ... for a rim the other fingers stay straight, above it (a fist would reach below a low bowl, into the table)
_RIM_OPEN = _shape(FFJ2=1.2, FFJ1=1.0, THJ4=0.75, THJ3=0.3)
_RIM_CLOSED = _shape(FFJ2=1.2, FFJ1=1.0, THJ4=0.75, THJ3=1.0, THJ1=0.1)
# Hook: the four fingers curl, the thumb stays aside.
_HOOK_CLOSED = _shape(FFJ2=1.4, FFJ1=1.3, MFJ2=1.4, MFJ1=1.3, RFJ2=1.4, RFJ1=1.3, LFJ2=1.4, LFJ1=1.3, THJ4=0.6,
                      THJ3=0.6)  # fmt: skip
# Spherical: fingers spread (J3 abduction, little finger cupped by LFJ4), thumb opposed.
_SPHERE_OPEN = _shape(FFJ3=-0.3, RFJ3=-0.2, LFJ3=-0.34, LFJ4=0.3, FFJ2=0.4, MFJ2=0.4, RFJ2=0.4, LFJ2=0.4, THJ4=1.0,
                      THJ3=1.0)  # fmt: skip
_SPHERE_CLOSED = _shape(FFJ3=-0.3, RFJ3=-0.2, LFJ3=-0.34, LFJ4=0.6, FFJ2=1.1, FFJ1=0.9, MFJ2=1.1, MFJ1=0.9,
                        RFJ2=1.1, RFJ1=0.9, LFJ2=1.1, LFJ1=0.9, THJ4=1.0, THJ3=1.2, THJ2=0.2, THJ1=0.4, THJ0=-0.5)  # fmt: skip
# Precision: a claw of the five fingertips.
# (open enough that a 4.5 cm object fits between the fingertips, x = 0.13 in the grasp frame, and the thumb, 0.06)
_CLAW_OPEN = _shape(FFJ2=0.35, FFJ1=0.2, MFJ2=0.35, MFJ1=0.2, RFJ2=0.35, RFJ1=0.2, LFJ2=0.35, LFJ1=0.2, LFJ4=0.3,
                    THJ4=1.0, THJ3=1.1)  # fmt: skip
_CLAW_CLOSED = _shape(FFJ2=1.1, FFJ1=0.9, MFJ2=1.1, MFJ1=0.9, RFJ2=1.1, RFJ1=0.9, LFJ2=1.1, LFJ1=0.9, LFJ4=0.5,
                      THJ4=1.0, THJ3=1.2, THJ2=0.2, THJ1=0.5, THJ0=-0.6)  # fmt: skip
_PINCHERS = ("thdistal", "thmiddle")

#: THE ten grasp types of the pipeline (Section 5.2.5, Figure 5.3), index = position.  Strategies and ranges were
#: tuned on this object set in this simulator (docs/demonstration.md has the measured success per type); where the
#: obvious object did not work with the Shadow hand the type's classes say what does (see `description`).
GRASP_TYPES: tuple[GraspType, ...] = (
    GraspType(
        0,
        "power_wrap",
        ("can", "bottle", "shaker", "jug"),
        "side power grasp: palm against the side of an upright can or bottle, fingers wrapped round its far side, "
        "thumb opposing",
        "side",
        "axis",
        H.OPEN,
        H.CLOSED,
        flip=False,  # thumb up: the thumb side reaches 9 cm from the palm centre, into the table if down
        ranges={"height": (0.55, 0.75), "depth": (-0.005, 0.005), "roll": (-0.15, 0.15), "shift": (0.02, 0.045)},
        requires=(_THUMB, _FINGERS),
        fits={"height": (0.1, 0.25), "width": (0.04, 0.08)},
    ),
    GraspType(
        1,
        "top_power",
        ("can", "shaker", "bottle"),
        "power grasp from above: palm on the top of an upright can, fingers and thumb curled down round its rim "
        "(a ball on the table cannot be wrapped from above without the fingertips striking the table)",
        "top",
        "top",
        H.OPEN,
        H.CLOSED,
        flip=False,
        ranges={"depth": (-0.002, 0.006), "roll": (-math.pi, math.pi), "shift": (0.01, 0.03)},
        requires=(_THUMB, _FINGERS, ("palm",)),
        fits={"height": (0.07, 0.16), "width": (0.04, 0.085)},
    ),
    GraspType(
        2,
        "pinch",
        ("box", "shaker", "can"),
        "two-finger pinch from above: thumb against the index fingertip across the top edge of a small box (the "
        "Shadow hand's pinching tips stop about 1.4 cm apart, so thinner edges are not pinched)",
        "top",
        "top",
        _TI_OPEN,
        _TI_CLOSED,
        tcp_links=("ffdistal", "thdistal"),
        align="pinch",
        ranges={"depth": (0.003, 0.02), "shift": (-0.02, 0.02), "lateral": (-0.015, 0.015)},
        requires=(_PINCHERS, ("ffdistal", "ffmiddle")),
        forbids=("palm",),
        fits={"thin": (0.015, 0.045), "height": (0.05, 0.2)},
    ),
    GraspType(
        3,
        "tripod",
        ("shaker", "box", "bottle"),
        "tripod from above: thumb against the index and middle fingertips on the top of a small upright object",
        "top",
        "top",
        H.PINCH_OPEN,
        H.PINCH_CLOSED,
        tcp_links=("ffdistal", "mfdistal", "thdistal"),
        align="pinch",
        ranges={"depth": (0.01, 0.03)},
        requires=(_PINCHERS, ("ffdistal", "ffmiddle"), ("mfdistal", "mfmiddle")),
        forbids=("palm",),
        fits={"width": (0.0, 0.075), "height": (0.05, 0.22)},
    ),
    GraspType(
        4,
        "lateral_pinch",
        ("spatula", "knife", "fork", "spoon"),
        "lateral (key) pinch from above: the thumb pad presses the flat blade of a spatula standing in its cup "
        "against the side of the curled index",
        "top",
        "top",
        _KEY_OPEN,
        _KEY_CLOSED,
        tcp_links=("ffmiddle", "thdistal"),
        align="pinch",
        ranges={"depth": (0.01, 0.035), "shift": (0.0, 0.015), "lateral": (-0.01, 0.01)},
        requires=(_PINCHERS, ("ffmiddle", "ffproximal", "ffdistal")),
        forbids=("palm",),
        fits={"thin": (0.0, 0.02)},
    ),
    GraspType(
        5,
        "handle_hook",
        ("mug", "jug", "teacup"),
        "hook grasp from above: fingers across the top of a mug's side handle, curled down through it, thumb aside",
        "top",
        "handle",
        H.OPEN,
        _HOOK_CLOSED,
        flip=False,
        # roll -pi/2: fingers along the object's y axis, across the handle (which lies in the x-z plane)
        ranges={
            "elevation": (75 * _DEG, 90 * _DEG),
            "roll": (-_HALF_PI - 0.2, -_HALF_PI + 0.2),
            "depth": (-0.008, 0.003),
            "shift": (0.05, 0.085),
            "strength": (0.8, 1.0),
        },
        requires=(_FINGERS,),
        tube=0.006,
    ),
    GraspType(
        6,
        "spherical",
        ("ball", "shaker", "can"),
        "spherical grasp from above: fingers spread and thumb opposed round a ball, which sits under the base of "
        "the fingers",
        "top",
        "top",
        _SPHERE_OPEN,
        _SPHERE_CLOSED,
        flip=False,
        ranges={
            "depth": (-0.012, 0.0),
            "roll": (-math.pi, math.pi),
            "shift": (0.055, 0.085),
            "lateral": (-0.01, 0.02),
            "strength": (0.75, 0.95),
        },
        requires=(_THUMB, _FINGERS),
        fits={"width": (0.0, 0.1), "height": (0.0, 0.16)},
    ),
    GraspType(
        7,
        "rim",
        ("bowl", "funnel", "pan"),
        "rim pinch from above: the thumb pad presses the wall of a bowl, at its rim, against the side of the curled "
        "index",
        "top",
        "rim",
        _RIM_OPEN,
        _RIM_CLOSED,
        tcp_links=("ffmiddle", "thdistal"),
        align="pinch",
        flip=False,
        ranges={
            "depth": (0.006, 0.02),
            "roll": (math.pi - 0.2, math.pi + 0.2),
            "shift": (0.0, 0.015),
            "lateral": (-0.01, 0.01),
        },  # fmt: skip
        requires=(_PINCHERS, ("ffmiddle", "ffproximal", "ffdistal")),
        forbids=("palm",),
        fits={"width": (0.1, 0.25), "height": (0.045, 0.08)},
    ),
    GraspType(
        8,
        "precision",
        ("shaker", "box", "ball"),
        "precision grasp from above: the five fingertips and the thumb tip on a small object (at most 4.5 cm "
        "across the fingers' closing direction), the palm clear of it",
        "top",
        "top",
        _CLAW_OPEN,
        _CLAW_CLOSED,
        align="fingers",  # the fingertips close along the fingers onto the thumb: across the object's thin axis
        ranges={
            "depth": (-0.02, -0.008),
            "shift": (0.088, 0.102),  # the object's centre midway between the open fingertips and the thumb
            "lateral": (-0.01, 0.01),
            "strength": (0.85, 1.05),
        },
        requires=(("thdistal",), ("ffdistal", "mfdistal", "rfdistal", "lfdistal")),
        forbids=("palm",),
        fits={"thin": (0.0, 0.045), "width": (0.0, 0.075), "height": (0.0, 0.12)},
    ),
    GraspType(
        9,
        "palm_down_cylindrical",
        ("box", "can", "shaker"),
        "palm-down cylindrical grasp: palm on the top of a box, fingers curled down its far face, thumb down its "
        "near side",
        "top",
        "top",
        H.OPEN,
        H.CLOSED,
        align="fingers",
        ranges={
            "depth": (-0.005, 0.005),
            "shift": (0.045, 0.07),
            "lateral": (-0.02, 0.0),
            "strength": (0.65, 0.9),  # harder closing tips the box up by its far edge
        },
        requires=(_THUMB, _FINGERS),  # the closing fingers lift the palm off the top
        fits={"thin": (0.0, 0.08), "height": (0.06, 0.16)},
    ),
)

GRASP_TYPE_NAMES = tuple(g.name for g in GRASP_TYPES)


def grasp_type(key: int | str) -> GraspType:
    """A grasp type by index (0-9) or name."""
    if isinstance(key, (int, np.integer)):
        return GRASP_TYPES[int(key)]
    return GRASP_TYPES[GRASP_TYPE_NAMES.index(str(key))]


GRASP_TYPE_SCHEMA = pa.schema(
    [
        ("grasp_type_index", pa.int32()),
        ("grasp_type", pa.string()),
        ("classes", pa.list_(pa.string())),
        ("description", pa.string()),
        ("approach", pa.string()),
        ("aim", pa.string()),
    ]
)


def grasp_types_table() -> pd.DataFrame:
    """The ten grasp types as a table (GRASP_TYPE_SCHEMA): index 0-9, name, suitable classes, description."""
    return pd.DataFrame(
        {
            "grasp_type_index": np.array([g.index for g in GRASP_TYPES], np.int32),
            "grasp_type": [g.name for g in GRASP_TYPES],
            "classes": [list(g.classes) for g in GRASP_TYPES],
            "description": [g.description for g in GRASP_TYPES],
            "approach": [g.approach for g in GRASP_TYPES],
            "aim": [g.aim for g in GRASP_TYPES],
        }
    )


# ----------------------------------------------------------------------------------------------
# Hand geometry helpers (forward kinematics at zero wrist pose, in the grasp frame)
# ----------------------------------------------------------------------------------------------
def _links_in_grasp_frame(ctrl: np.ndarray) -> dict[str, np.ndarray]:
    """Centre of every collision capsule/box of the hand, grasp frame, at actuator targets `ctrl`."""
    fk = _fk()
    xp, xm = fk(np.zeros(3), np.array([1.0, 0, 0, 0]), H.ctrl_to_joints(ctrl))
    gp, _ = fk.geom_poses(xp, xm)
    c, r = H.palm_offset()
    return {g.split(":")[1][2:]: (gp[0, i] - c) @ r for i, g in enumerate(fk.geoms)}


def _tool_point(ctrl: np.ndarray, links: Sequence[str]) -> np.ndarray:
    if not links:
        return np.zeros(3)
    p = _links_in_grasp_frame(ctrl)
    return np.mean([p[k] for k in links], axis=0)


def _closing_axis(ctrl: np.ndarray, links: Sequence[str]) -> np.ndarray:
    p = _links_in_grasp_frame(ctrl)
    thumb = [k for k in links if k.startswith("th")]
    fingers = [k for k in links if not k.startswith("th")]
    if not thumb or not fingers:
        return np.array([1.0, 0, 0])
    a = np.mean([p[k] for k in thumb], axis=0) - np.mean([p[k] for k in fingers], axis=0)
    return a / np.linalg.norm(a)


_FK_CACHE: list[H.HandFK] = []


def _fk() -> H.HandFK:
    if not _FK_CACHE:
        _FK_CACHE.append(H.HandFK())
    return _FK_CACHE[0]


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


def _state_layout(m: mujoco.MjModel) -> dict[str, slice]:
    """Offsets in an mjSTATE_FULLPHYSICS vector (time, qpos, qvel, ...), as the executor stores states."""
    return {"time": slice(0, 1), "qpos": slice(1, 1 + m.nq), "qvel": slice(1 + m.nq, 1 + m.nq + m.nv)}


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
    from pipeline.grasping.candidates import Clearance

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


# ----------------------------------------------------------------------------------------------
# Demonstration scenes
# ----------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class DemoConfig:
    """Settings of the demonstrator (a `grasping.demonstrate` config mapping; every key optional)."""

    max_tries: int = 64  # executed grasps per type, over all its objects
    batch: int = 16  # grasps sampled and executed together (one `mujoco.rollout` call)
    objects_per_type: int = 2  # objects of suitable classes tried in turn (each gets max_tries / objects_per_type)
    max_draws: int = 8  # batches of draws per executed batch before giving up on an object (invalid proposals)
    # a demonstration: success (5.3.3) without table contact, no contact at waypoint 0, in hand at the end, and
    # in-hand motion from the grip to the end of the hold within these limits
    max_slip_m: float = 0.04
    max_slip_rad: float = 0.8
    # a batch whose best demonstration is at least this stable ends the search early (score below)
    good_score: float = 4.0
    slip_scale_m: float = 0.01  # stability score = slip / slip_scale_m + rotation / slip_scale_rad
    slip_scale_rad: float = 0.1
    back: float = 0.12  # approach length, m
    settle_s: float = 1.5  # utensils leaning in their cup and balls take about 1 s to come to rest
    friction: float = 0.75  # the middle of Section 5.4's [0.5, 1]
    views: int = 7  # Section 5.2.5
    view_distance: float = 0.6  # m from the table centre (Section 5.3.3's camera distances are 0.45-0.75 m)
    view_elevations_deg: tuple[float, ...] = (30.0, 43.5, 57.0)  # cycled over the views (5.3.3: 30-57 deg)
    threads: int = 2

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any] | None) -> DemoConfig:
        cfg = dict(cfg or {})
        kw = {}
        for k, f in cls.__dataclass_fields__.items():
            if k in cfg:
                kw[k] = tuple(cfg[k]) if isinstance(cfg[k], list) else type(f.default)(cfg[k])
        return cls(**kw)


def choose_objects(catalog: pd.DataFrame, gt: GraspType, rng: np.random.Generator, split: str = "train") -> list:
    """Training objects of the type's suitable classes whose size suits the strategy (`GraspType.fits`, when the
    catalogue has dims), in the order the demonstrator tries them: round robin over the classes in the type's
    order (so a second try goes to another class), objects of one class in a seeded random order.  Dict rows."""
    objs = catalog[catalog["split"] == split] if "split" in catalog else catalog
    if {"dim_x", "dim_y", "dim_z"} <= set(objs.columns):
        objs = objs[[gt.suits(d) for d in objs[["dim_x", "dim_y", "dim_z"]].to_numpy()]]
    queues = []
    for cls in gt.classes:
        rows = objs[objs["class_name"] == cls].sort_values("object_id")
        queues.append([rows.iloc[int(i)].to_dict() for i in rng.permutation(len(rows))])
    out = []
    for r in range(max((len(q) for q in queues), default=0)):
        out += [q[r] for q in queues if r < len(q)]
    return out


def view_cameras(cfg: DemoConfig, target_xy: Sequence[float] = (0.0, 0.0), target_z: float = 0.0) -> dict:
    """The fixed spread of `cfg.views` demonstration views (5.2.5): azimuths evenly round the object
    (2 pi k / V), elevations cycling through `cfg.view_elevations_deg`, all at `cfg.view_distance` from the
    table's centre (the scenes' convention, 5.3.3 step 2), looking at the object's settled centre
    (`target_xy`, `target_z`; the demonstration object stands at the table's centre)."""
    v = int(cfg.views)
    az = 2 * math.pi * np.arange(v) / v
    el = np.deg2rad(np.resize(np.asarray(cfg.view_elevations_deg, float), v))
    target = np.tile([float(target_xy[0]), float(target_xy[1]), float(target_z)], (v, 1))
    return {"azimuth": az, "elevation": el, "distance": np.full(v, cfg.view_distance), "target": target}


def demo_scene_row(obj: Mapping[str, Any], gt: GraspType, rng: np.random.Generator, seed: int, cfg: DemoConfig):
    """A `scenes.SCENE_SCHEMA` row for demonstrating `gt` on `obj`, as a person would set it up: the object at the
    table's centre, upright (mugs and cups too), turned by a seeded yaw; utensils in their cup of water; scale 1,
    the middle of its class's weight range, friction `cfg.friction`.  Its cameras are the demonstration views
    (`view_cameras`, looking at the table centre until the settled pose is known)."""
    placement = "in_water_cup" if str(obj.get("placement")) == "in_water_cup" else "upright_turn"
    lo, hi = S.weight_range_g(obj)
    cams = view_cameras(cfg)
    return {
        "scene_id": f"demo-{gt.index:02d}-{obj['object_id']}",
        "split": "train",
        "shard": 0,
        "index": gt.index,
        "object_id": str(obj["object_id"]),
        "class_name": str(obj["class_name"]),
        "model_path": str(obj.get("model_path", "")),
        "placement": placement,
        "scale": 1.0,
        "mass_kg": (lo + hi) / 2000.0,
        "friction": float(cfg.friction),
        "pos_x": 0.0,
        "pos_y": 0.0,
        "quat": T.yaw_quat(rng.uniform(0, 2 * math.pi)).tolist(),
        "cam_azimuth": cams["azimuth"].tolist(),
        "cam_elevation": cams["elevation"].tolist(),
        "cam_distance": cams["distance"].tolist(),
        "cam_target": cams["target"].tolist(),
        "reference_view": 0,
        "seed": int(seed),
    }


# ----------------------------------------------------------------------------------------------
# Search
# ----------------------------------------------------------------------------------------------
@dataclass
class Trial:
    """The executed grasps of one search and the best demonstration among them (None if none qualified)."""

    attempts: pd.DataFrame  # one row per executed grasp: object, params, outcome, stability
    best: dict | None  # the recorded demonstration (see `record`)
    tries: int
    successes: int
    objects: list[str]
    wall_s: float


def _hand_addresses(m: mujoco.MjModel) -> tuple[int, np.ndarray]:
    root = int(m.jnt_qposadr[m.joint(H.ROOT_JOINT).id])
    joints = np.array([m.jnt_qposadr[m.joint(H.PREFIX + j).id] for j in H.JOINTS])
    return root, joints


def _phase_steps(timing: R.Timing, dt: float) -> dict[str, int]:
    n_app = int(round(timing.approach_s / dt))
    n_close = int(round(timing.close_s / dt))
    n_lift = int(round(timing.lift_s / dt))
    return {"approach": n_app, "grip": n_app + n_close - 1, "lift_end": n_app + n_close + n_lift - 1}


def palm_poses(scene: S.Scene, states: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World pose of the palm body, (K, 3) and (K, 3, 3), in states (K, nstate) (batched forward kinematics)."""
    m = scene.model
    q = _state_layout(m)["qpos"].start
    hq, jq = _hand_addresses(m)
    s = np.nan_to_num(np.atleast_2d(states))
    quat = s[:, q + hq + 3 : q + hq + 7]
    quat = np.where(np.linalg.norm(quat, axis=1, keepdims=True) > 0, quat, [1.0, 0, 0, 0])
    fk = _fk()
    xpos, xmat = fk(s[:, q + hq : q + hq + 3], quat, s[:, q + jq])
    palm = fk.index("palm")
    return xpos[:, palm], xmat[:, palm]


def in_hand_motion(scene: S.Scene, state: np.ndarray, i0: int, i1: int) -> tuple[np.ndarray, np.ndarray]:
    """Object translation (m) and rotation (rad) relative to the palm between steps i0 and i1 of states
    (K, nstep, nstate): the slip and turn of the object in the hand.  Relative to the palm, not the wrist mount:
    the squeeze deflects the actuated wrist joints by about 0.1 rad, which springs back during the lift."""
    m = scene.model
    oq = _state_layout(m)["qpos"].start + scene.object_qpos
    rel = []
    for i in (i0, i1):
        s = np.nan_to_num(state[:, i])
        pp, pr = palm_poses(scene, s)
        op, oqt = s[:, oq : oq + 3], s[:, oq + 3 : oq + 7]
        orot = T.quat_to_mat(np.where(np.linalg.norm(oqt, axis=1, keepdims=True) > 0, oqt, [1.0, 0, 0, 0]))
        rel.append((np.einsum("kji,kj->ki", pr, op - pp), np.swapaxes(pr, 1, 2) @ orot))
    trans = np.linalg.norm(rel[1][0] - rel[0][0], axis=1)
    dr = np.swapaxes(rel[0][1], 1, 2) @ rel[1][1]
    rot = np.arccos(np.clip((np.trace(dr, axis1=1, axis2=2) - 1) / 2, -1, 1))
    return trans, rot


def search(
    gt: GraspType,
    objects: Sequence[Mapping[str, Any]],
    rng: np.random.Generator,
    cfg: DemoConfig = DemoConfig(),
    *,
    executor: R.Executor | None = None,
    timing: R.Timing | None = None,
    root: str | Path = ".",
    physics: Mapping[str, Any] | None = None,
    hand_settings: H.HandSettings | None = None,
    seed: int = 0,
) -> Trial:
    """Find the most stable successful grasp of type `gt` on the first of `objects` that yields one.

    Per object (at most `cfg.objects_per_type` on which grasps could be placed, each with an equal share of
    `cfg.max_tries`; an object the strategy cannot be placed on is skipped after `cfg.max_draws`): build the scene
    (`demo_scene_row`), settle it once, then repeatedly draw `cfg.batch` parameter rows, drop the invalid proposals
    (`propose`), execute the rest in one `Executor.run`, and score them.  A grasp qualifies when it succeeds
    (5.3.3), touches the table at no time before the lift, does not touch the object at the first waypoint, still
    touches it at the end, and the object moves less than `cfg.max_slip_m` / `cfg.max_slip_rad` in the hand from
    the grip (after closing) to the end of the hold; the most stable (smallest slip / slip_scale_m + turn /
    slip_scale_rad) wins.  The search ends when a batch yields a score <= `cfg.good_score`, or the budget is spent.
    """
    from pipeline.grasping.candidates import Clearance
    from pipeline.sim.stages import object_source

    t0 = time.perf_counter()
    timing = timing or R.Timing()
    own = executor is None
    ex = executor or R.Executor(cfg.threads)
    clearance = Clearance()
    rows, best, tries, successes, tried = [], None, 0, 0, []
    per_object = max(1, int(cfg.max_tries) // max(1, int(cfg.objects_per_type)))
    try:
        searched = 0  # objects on which grasps were executed; one the strategy cannot be placed on does not count
        for obj in list(objects)[: 3 * max(1, int(cfg.objects_per_type))]:
            if best is not None or tries >= cfg.max_tries or searched >= max(1, int(cfg.objects_per_type)):
                break
            row = demo_scene_row(obj, gt, rng, seed, cfg)
            scene = S.build_scene(row, object_source(row, root), physics=physics, hand_settings=hand_settings)
            base = S.initial_state(scene, settle_s=cfg.settle_s)
            geo = object_geometry(scene, base)
            tried.append(str(obj["object_id"]))
            used = 0
            while used < per_object and tries < cfg.max_tries:
                n = min(cfg.batch, per_object - used, cfg.max_tries - tries)
                params, wps, close = _draw_valid(gt, geo, rng, n, cfg, clearance)
                if len(params) == 0:
                    break  # the strategy cannot be placed on this object: try the next one
                if used == 0:
                    searched += 1
                res = ex.run(scene, wps, close, timing, keep=len(wps), base_state=base)
                stats = _score(gt, scene, res, timing, cfg, base)
                att = pd.concat([res.outcomes.drop(columns=["candidate_id"]), stats], axis=1)
                att.insert(0, "try", np.arange(tries, tries + len(wps), dtype=np.int32))
                att.insert(0, "object_id", str(obj["object_id"]))
                att.insert(0, "grasp_type", gt.name)
                att.insert(0, "grasp_type_index", np.int32(gt.index))
                for j, name in enumerate(PARAMS):
                    att[name] = params[:, j]
                rows.append(att)
                tries += len(wps)
                used += len(wps)
                successes += int(att["qualified"].sum())
                ok = np.flatnonzero(att["qualified"].to_numpy())
                if len(ok):
                    i = int(ok[np.argmin(att["score"].to_numpy()[ok])])
                    if best is None or att["score"].iloc[i] < best["score"]:
                        best = record(gt, row, scene, geo, base, wps[i], close[i], params[i], res, i, timing)
                        best.update(
                            {k: float(att[k].iloc[i]) for k in ("score", "push_m", "push_rad", "slip_m", "slip_rad")}
                        )
                    if best["score"] <= cfg.good_score:
                        break
    finally:
        if own:
            ex.close()
    attempts = pd.concat(rows, ignore_index=True) if rows else pd.DataFrame()
    return Trial(attempts, best, tries, successes, tried, time.perf_counter() - t0)


def _draw_valid(gt, geo, rng, n, cfg, clearance):
    """Up to n valid proposals, drawing batches of n until enough are valid or `cfg.max_draws` batches are spent."""
    ps, ws, cs = [], [], []
    got = 0
    for _ in range(int(cfg.max_draws)):
        p = sample_params(gt, rng, n)
        w, c, ok = propose(gt, geo, p, back=cfg.back, clearance=clearance)
        ps.append(p[ok])
        ws.append(w[ok])
        cs.append(c[ok])
        got += int(ok.sum())
        if got >= n:
            break
    return np.concatenate(ps)[:n], np.concatenate(ws)[:n], np.concatenate(cs)[:n]


def object_motion(scene: S.Scene, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Object translation (m) and rotation (rad) in the world between states a and b (K, nstate)."""
    oq = _state_layout(scene.model)["qpos"].start + scene.object_qpos
    a, b = np.nan_to_num(np.atleast_2d(a)), np.nan_to_num(np.atleast_2d(b))
    trans = np.linalg.norm(b[:, oq : oq + 3] - a[:, oq : oq + 3], axis=1)
    dq = T.quat_mul(T.quat_conj(a[:, oq + 3 : oq + 7]), b[:, oq + 3 : oq + 7])
    rot = 2 * np.arccos(np.clip(np.abs(dq[:, 0]) / np.maximum(np.linalg.norm(dq, axis=1), 1e-12), 0, 1))
    return trans, rot


def _score(
    gt: GraspType, scene: S.Scene, res: R.RolloutResult, timing: R.Timing, cfg: DemoConfig, base: np.ndarray
) -> pd.DataFrame:
    """Per executed grasp: first-waypoint contact, how far closing pushed the object from its settled pose
    (`push_m`, `push_rad`: the demonstration's views show the settled pose, so the grip must match it), in-hand
    slip from the grip to the end of the hold (`slip_m`, `slip_rad`), whether it qualifies as a demonstration,
    the links touching the object at the grip and whether they make the type's grasp (`GraspType.grip_matches`),
    and its stability score (push + slip, scaled; lower is better)."""
    o = res.outcomes
    steps = _phase_steps(timing, res.timestep)
    slip, turn = in_hand_motion(scene, res.state, steps["grip"], res.state.shape[1] - 1)
    push, push_rot = object_motion(scene, np.broadcast_to(base, res.state[:, 0].shape), res.state[:, steps["grip"]])
    first_contact = res.sensordata[:, 0, HAND_OBJECT] > 0  # hand-object contact after the first step
    links = [""] * len(o)
    intended = np.zeros(len(o), bool)
    for i in np.flatnonzero(o["success"].to_numpy()):  # contacts only where they can matter
        got = grip_contacts(scene, res.state[i, steps["grip"]])[0]
        links[i] = " ".join(sorted(set(got)))
        intended[i] = gt.grip_matches(got)
    qualified = (
        o["success"].to_numpy()
        & intended
        & ~o["table_collision"].to_numpy()
        & ~first_contact
        & (o["contacts_end"].to_numpy() > 0)
        & (slip <= cfg.max_slip_m)
        & (turn <= cfg.max_slip_rad)
        & (push <= cfg.max_slip_m)
        & (push_rot <= cfg.max_slip_rad)
    )
    score = (slip + push) / cfg.slip_scale_m + (turn + push_rot) / cfg.slip_scale_rad
    return pd.DataFrame(
        {
            "first_contact": first_contact,
            "grip_links": links,
            "intended": intended,
            "push_m": push,
            "push_rad": push_rot,
            "slip_m": slip,
            "slip_rad": turn,
            "qualified": qualified,
            "score": score,
        }
    )


# ----------------------------------------------------------------------------------------------
# Recording (5.2.1, 5.2.2)
# ----------------------------------------------------------------------------------------------
def grip_contacts(scene: S.Scene, state: np.ndarray) -> tuple[list[str], np.ndarray]:
    """Hand-object contacts in a state: the hand body (link) of each, and the contact position (world)."""
    m = scene.model
    d = mujoco.MjData(m)
    mujoco.mj_setState(m, d, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    mujoco.mj_forward(m, d)
    obj = set(int(g) for g in scene.object_geoms)
    hand = set(int(g) for g in scene.hand_geoms)
    links, pos = [], []
    for c in d.contact[: d.ncon]:
        g1, g2 = int(c.geom1), int(c.geom2)
        if (g1 in obj and g2 in hand) or (g2 in obj and g1 in hand):
            g = g2 if g1 in obj else g1
            links.append(m.body(int(m.geom_bodyid[g])).name.removeprefix(H.PREFIX))
            pos.append(np.array(c.pos))
    return links, np.array(pos).reshape(-1, 3)


def record(
    gt: GraspType,
    row: Mapping[str, Any],
    scene: S.Scene,
    geo: ObjectGeometry,
    base: np.ndarray,
    waypoints: np.ndarray,
    close_ctrl: np.ndarray,
    params: np.ndarray,
    res: R.RolloutResult,
    i: int,
    timing: R.Timing,
) -> dict:
    """A demonstration as a human one is recorded (5.2.1, 5.2.2): the commanded trajectory, and the hand as the
    simulator had it -- wrist pose and 24 joint angles at each waypoint time of the approach and at the grip
    (after closing) -- with the object's settled pose, its pose at the grip and the grip's contacts."""
    m = scene.model
    lay = _state_layout(m)
    q = lay["qpos"].start
    hq, jq = _hand_addresses(m)
    oq = q + scene.object_qpos
    steps = _phase_steps(timing, res.timestep)
    st = res.state[i]
    # waypoint k is reached at approach step k (n_app / 9) - 1 (control_sequence's schedule); waypoint 0 = start
    at = [None] + [int(round(k * steps["approach"] / (NWAYPOINTS - 1))) - 1 for k in range(1, NWAYPOINTS)]
    init = R.initial_states(scene, base, waypoints[None, 0])[0]
    app = np.stack([init if a is None else st[a] for a in at])
    grip = st[steps["grip"]]
    links, cpos = grip_contacts(scene, grip)
    o = res.outcomes.iloc[i]
    return {
        "row": dict(row),
        "waypoints": np.asarray(waypoints, float),
        "close_ctrl": np.asarray(close_ctrl, float),
        "params": np.asarray(params, float),
        "approach_wrist_pos": app[:, q + hq : q + hq + 3],
        "approach_wrist_quat": app[:, q + hq + 3 : q + hq + 7],
        "approach_joints": app[:, q + jq],
        "grip_wrist_pos": grip[q + hq : q + hq + 3],
        "grip_wrist_quat": grip[q + hq + 3 : q + hq + 7],
        "grip_joints": grip[q + jq],
        "object_pos": geo.pos.copy(),
        "object_quat": geo.quat,
        "object_grip_pos": grip[oq : oq + 3],
        "object_grip_quat": grip[oq + 3 : oq + 7],
        "object_lo": geo.lo.copy(),
        "object_hi": geo.hi.copy(),
        "contact_links": links,
        "contact_pos": cpos,
        "lift_gain_m": float(o["lift_gain_m"]),
        "hold_trans_m": float(o["hold_trans_m"]),
        "hold_rot_rad": float(o["hold_rot_rad"]),
        "contacts_end": int(o["contacts_end"]),
        # the whole executed trajectory, for MCAP (not stored in the table)
        "trajectory": {
            "timestep": res.timestep,
            "wrist_pos": st[:, q + hq : q + hq + 3],
            "wrist_quat": st[:, q + hq + 3 : q + hq + 7],
            "joints": st[:, q + jq],
            "object_pos": st[:, oq : oq + 3],
            "object_quat": st[:, oq + 3 : oq + 7],
        },
    }


def _pose_mat(pos, quat) -> np.ndarray:
    t = np.eye(4)
    t[:3, :3] = T.quat_to_mat(np.asarray(quat, float))
    t[:3, 3] = pos
    return t


def settled_grip(demo: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """The grip's wrist pose relative to the object, placed on the object's settled pose (the pose its views
    show): T_settled T_object_at_grip^-1 T_wrist_at_grip.  Closing moves the object a little (`push_m`); the
    contact models (Eq. 5.3-5.4) need the hand where it holds the object, relative to the cloud."""
    t = (
        _pose_mat(demo["object_pos"], demo["object_quat"])
        @ np.linalg.inv(_pose_mat(demo["object_grip_pos"], demo["object_grip_quat"]))
        @ _pose_mat(demo["grip_wrist_pos"], demo["grip_wrist_quat"])
    )
    return t[:3, 3].copy(), T.mat_to_quat(t[:3, :3])


# ----------------------------------------------------------------------------------------------
# All ten demonstrations
# ----------------------------------------------------------------------------------------------
def _f64(n: int) -> pa.DataType:
    return pa.list_(pa.float64(), n)


DEMO_SCHEMA = pa.schema(
    [
        ("grasp_type_index", pa.int32()),
        ("grasp_type", pa.string()),
        ("found", pa.bool_()),  # False: no grasp of this type qualified within the budget (the rest is null)
        *[f for f in S.SCENE_SCHEMA],  # the demonstration scene (object at the table centre, its 7 cameras)
        ("settle_s", pa.float64()),  # settling before the grasp; replays need the same
        ("object_pos", _f64(3)),  # settled object pose (world; before the grasp; what the views show)
        ("object_quat", _f64(4)),
        ("object_lo", _f64(3)),  # bounding box in the object frame, m
        ("object_hi", _f64(3)),
        ("params", _f64(len(PARAMS))),  # the strategy's parameters, in `PARAMS` order
        ("waypoints", _f64(NWAYPOINTS * H.NWAYPOINT)),  # 10 x 27 commanded, MuJoCo control order (hand.py)
        ("close_ctrl", _f64(H.NCTRL)),
        ("approach_wrist_pos", _f64(NWAYPOINTS * 3)),  # actual wrist pose at each waypoint's time (5.2.2)
        ("approach_wrist_quat", _f64(NWAYPOINTS * 4)),
        ("approach_joints", _f64(NWAYPOINTS * NJOINTS)),  # actual 24 joint angles (hand.JOINTS order)
        ("grip_wrist_pos", _f64(3)),  # actual, after closing (5.2.1 "the final hand pose")
        ("grip_wrist_quat", _f64(4)),
        ("grip_joints", _f64(NJOINTS)),
        ("grip_wrist_pos_settled", _f64(3)),  # the grip relative to the object, on its settled pose
        ("grip_wrist_quat_settled", _f64(4)),
        ("object_grip_pos", _f64(3)),  # object pose at the grip
        ("object_grip_quat", _f64(4)),
        ("contact_links", pa.list_(pa.string())),  # hand-object contacts at the grip: link of each
        ("contact_pos", pa.list_(pa.float64())),  # ... and its world position (flattened n x 3)
        ("lift_gain_m", pa.float64()),
        ("hold_trans_m", pa.float64()),
        ("hold_rot_rad", pa.float64()),
        ("contacts_end", pa.int32()),
        ("push_m", pa.float64()),  # object motion from its settled pose to the grip
        ("push_rad", pa.float64()),
        ("slip_m", pa.float64()),  # object motion in the hand (palm frame) from the grip to the end of the hold
        ("slip_rad", pa.float64()),
        ("score", pa.float64()),  # stability score (lower = more stable)
        ("tries", pa.int32()),  # executed grasps of the search
        ("qualified", pa.int32()),  # ... that qualified as demonstrations
        ("successes", pa.int32()),  # ... that lifted the object (5.3.3)
        ("objects_tried", pa.list_(pa.string())),
        ("search_s", pa.float64()),  # wall time of the search
    ]
)

ATTEMPT_COLUMNS = (
    "grasp_type_index grasp_type object_id try outcome success table_collision lift_gain_m hold_trans_m "
    "hold_rot_rad contacts_end first_contact grip_links intended push_m push_rad slip_m slip_rad qualified score"
).split() + list(PARAMS)


@dataclass
class Demonstrations:
    """What `demonstrate` returns: the table (DEMO_SCHEMA, one row per type), every executed attempt, and the
    kept trajectories of the demonstrations (for MCAP; not stored in the table)."""

    demos: pd.DataFrame
    attempts: pd.DataFrame
    trajectories: dict[int, dict]  # grasp_type_index -> executed trajectory (`record`'s "trajectory")


def _row(gt: GraspType, trial: Trial, cfg: DemoConfig) -> dict:
    row: dict[str, Any] = {f.name: None for f in DEMO_SCHEMA}
    row.update(grasp_type_index=gt.index, grasp_type=gt.name, found=trial.best is not None)
    row.update(
        tries=trial.tries,
        qualified=trial.successes,
        successes=int(trial.attempts["success"].sum()) if len(trial.attempts) else 0,
        objects_tried=list(trial.objects),
        search_s=trial.wall_s,
        settle_s=cfg.settle_s,
    )
    b = trial.best
    if b is None:
        return row
    row.update(b["row"])
    flat = {
        "waypoints": b["waypoints"],
        "approach_wrist_pos": b["approach_wrist_pos"],
        "approach_wrist_quat": b["approach_wrist_quat"],
        "approach_joints": b["approach_joints"],
        "contact_pos": b["contact_pos"],
    }
    for key in ("object_pos", "object_quat", "object_lo", "object_hi", "params", "close_ctrl", "grip_wrist_pos",
                "grip_wrist_quat", "grip_joints", "object_grip_pos", "object_grip_quat"):  # fmt: skip
        row[key] = np.asarray(b[key], float).tolist()
    for key, value in flat.items():
        row[key] = np.asarray(value, float).reshape(-1).tolist()
    row["contact_links"] = list(b["contact_links"])
    for key in ("lift_gain_m", "hold_trans_m", "hold_rot_rad", "push_m", "push_rad", "slip_m", "slip_rad", "score"):
        row[key] = float(b[key])
    row["contacts_end"] = int(b["contacts_end"])
    pos, quat = settled_grip(b)
    row["grip_wrist_pos_settled"], row["grip_wrist_quat_settled"] = pos.tolist(), quat.tolist()
    return row


def demonstrate(
    catalog: pd.DataFrame,
    seed: int,
    cfg: DemoConfig = DemoConfig(),
    *,
    types: Sequence[int | str] | None = None,
    root: str | Path = ".",
    physics: Mapping[str, Any] | None = None,
    hand_settings: H.HandSettings | None = None,
    timing: R.Timing | None = None,
    log=None,
) -> Demonstrations:
    """The ten demonstrations (Section 5.2.5): for each grasp type, choose training objects
    (`choose_objects`) and `search` them, with a generator derived from (seed, type name) so each type's result
    depends on nothing else.  The demonstration scenes' cameras look at the settled object (`view_cameras`)."""
    from pipeline.core.io import rng_for

    timing = timing or R.Timing()
    rows, attempts, traj = [], [], {}
    with R.Executor(cfg.threads) as ex:
        for key in GRASP_TYPE_NAMES if types is None else types:
            gt = grasp_type(key)
            rng = rng_for(seed, "demonstrate", gt.name)
            objects = choose_objects(catalog, gt, rng)
            trial = search(gt, objects, rng, cfg, executor=ex, timing=timing, root=root, physics=physics,
                           hand_settings=hand_settings, seed=seed)  # fmt: skip
            if trial.best is not None:
                b = trial.best
                centre = np.asarray(b["object_pos"]) + T.quat_to_mat(b["object_quat"]) @ (
                    (np.asarray(b["object_lo"]) + np.asarray(b["object_hi"])) / 2
                )
                b["row"]["cam_target"] = view_cameras(cfg, centre[:2], centre[2])["target"].tolist()
                traj[gt.index] = b["trajectory"]
            rows.append(_row(gt, trial, cfg))
            if len(trial.attempts):
                attempts.append(trial.attempts[ATTEMPT_COLUMNS])
            if log is not None:
                b = trial.best
                log.info(
                    "%d %s on %s: %s after %d tries (%d qualified, %.1f s)",
                    gt.index,
                    gt.name,
                    ",".join(trial.objects) or "-",
                    f"score {b['score']:.2f}" if b else "NOT FOUND",
                    trial.tries,
                    trial.successes,
                    trial.wall_s,
                )
    demos = pd.DataFrame(rows, columns=DEMO_SCHEMA.names)
    att = pd.concat(attempts, ignore_index=True) if attempts else pd.DataFrame(columns=ATTEMPT_COLUMNS)
    return Demonstrations(demos, att, traj)


def scene_of(demo: Mapping[str, Any]) -> dict:
    """The `scenes.SCENE_SCHEMA` row of a demonstration (rebuild it with `scenes.build_scene`)."""
    return {f.name: demo[f.name] for f in S.SCENE_SCHEMA}


def replay(
    demo: Mapping[str, Any],
    *,
    executor: R.Executor | None = None,
    root: str | Path = ".",
    physics: Mapping[str, Any] | None = None,
    hand_settings: H.HandSettings | None = None,
    timing: R.Timing | None = None,
    keep: bool = False,
) -> R.RolloutResult:
    """Run a recorded demonstration again in its rebuilt, re-settled scene (same waypoints and closing targets)."""
    from pipeline.sim.stages import object_source

    row = scene_of(demo)
    scene = S.build_scene(row, object_source(row, root), physics=physics, hand_settings=hand_settings)
    base = S.initial_state(scene, settle_s=float(demo["settle_s"]))
    w = np.asarray(demo["waypoints"], float).reshape(1, NWAYPOINTS, H.NWAYPOINT)
    c = np.asarray(demo["close_ctrl"], float).reshape(1, H.NCTRL)
    own = executor is None
    ex = executor or R.Executor(1)
    try:
        return ex.run(scene, w, c, timing or R.Timing(), keep=int(keep), base_state=base)
    finally:
        if own:
            ex.close()


# ----------------------------------------------------------------------------------------------
# Seven views of each demonstrated scene (5.2.5)
# ----------------------------------------------------------------------------------------------
DEMO_VIEW_SCHEMA = pa.schema(
    [
        ("grasp_type_index", pa.int32()),
        ("grasp_type", pa.string()),
        ("scene_id", pa.string()),
        ("object_id", pa.string()),
        ("view", pa.int32()),  # 0..6
        ("eye", _f64(3)),  # camera position, world, m
        ("quat", _f64(4)),  # camera-to-world rotation (w, x, y, z); looks along -z, y up (as sim_stages.VIEW_SCHEMA)
        ("target", _f64(3)),
        ("azimuth", pa.float64()),
        ("elevation", pa.float64()),
        ("distance", pa.float64()),
        ("fx", pa.float64()),
        ("fy", pa.float64()),
        ("cx", pa.float64()),
        ("cy", pa.float64()),
        ("width", pa.int32()),
        ("height", pa.int32()),
        ("backend", pa.string()),
        ("n_object_pixels", pa.int32()),
        ("shift", _f64(3)),  # Figure 5.9 calibration shift of this cloud, m
        ("n_points", pa.int32()),
        ("points", pa.binary()),  # float32 (n_points, 3), world frame (decode with sim_stages.decode_cloud)
        ("normals", pa.binary()),  # float32 (n_points, 3), towards the sensor
    ]
)


def render_views(
    demos: pd.DataFrame,
    seed: int,
    *,
    backend: str = "ray",
    root: str | Path = ".",
    intrinsics=None,
    noise=None,
    normal_neighbours: int = 16,
) -> pd.DataFrame:
    """The (grasp, view) clouds the generative model learns from (5.2.5: 7 views per demonstration, 70 models):
    each found demonstration's scene without the hand, the object in its settled pose (`object_pos/quat`, the
    pose before the grasp), rendered from the row's cameras (`view_cameras`) by the simulated depth sensor with
    its noise model (`pipeline.sim.camera`).  Noise is drawn from a generator per (seed, type, view)."""
    from pipeline.core.io import rng_for
    from pipeline.sim import camera as C
    from pipeline.sim.stages import object_source

    intr = intrinsics or C.Intrinsics()
    noise = noise or C.NoiseModel()
    rows = []
    for _, demo in demos[demos["found"].astype(bool)].iterrows():
        row = scene_of(demo)
        scene = S.build_scene(row, object_source(row, root), with_hand=False, offscreen=(intr.width, intr.height),
                              camera_fovy=intr.fovy_deg)  # fmt: skip
        qpos = scene.model.qpos0.copy()
        qpos[scene.object_qpos : scene.object_qpos + 3] = demo["object_pos"]
        qpos[scene.object_qpos + 3 : scene.object_qpos + 7] = demo["object_quat"]
        eyes, targets = C.view_poses(row)
        with C.DepthCamera(scene, intr, backend) as cam:
            cam.set_state(qpos)
            for v in range(len(eyes)):
                rng = rng_for(seed, "demo_views", str(demo["grasp_type"]), v)
                frame = cam.frame(eyes[v], targets[v])
                depth = cam.noisy(frame, rng, noise)
                cloud = C.object_cloud(cam, frame, depth, rng, noise, normal_neighbours)
                rows.append(
                    {
                        "grasp_type_index": int(demo["grasp_type_index"]),
                        "grasp_type": str(demo["grasp_type"]),
                        "scene_id": str(demo["scene_id"]),
                        "object_id": str(demo["object_id"]),
                        "view": v,
                        "eye": [float(x) for x in eyes[v]],
                        "quat": [float(x) for x in T.mat_to_quat(frame.rot)],
                        "target": [float(x) for x in targets[v]],
                        "azimuth": float(row["cam_azimuth"][v]),
                        "elevation": float(row["cam_elevation"][v]),
                        "distance": float(row["cam_distance"][v]),
                        "fx": intr.f,
                        "fy": intr.f,
                        "cx": intr.cx,
                        "cy": intr.cy,
                        "width": intr.width,
                        "height": intr.height,
                        "backend": backend,
                        "n_object_pixels": int(cloud["mask"].sum()),
                        "shift": [float(x) for x in cloud["shift"]],
                        "n_points": len(cloud["points"]),
                        "points": np.ascontiguousarray(cloud["points"], np.float32).tobytes(),
                        "normals": np.ascontiguousarray(cloud["normals"], np.float32).tobytes(),
                    }
                )
    return pd.DataFrame(rows, columns=DEMO_VIEW_SCHEMA.names)


def decode_cloud(view: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """(n, 3) points and normals of a DEMO_VIEW_SCHEMA row (float32, world frame)."""
    n = int(view["n_points"])
    return (
        np.frombuffer(view["points"], np.float32).reshape(n, 3),
        np.frombuffer(view["normals"], np.float32).reshape(n, 3),
    )


# ----------------------------------------------------------------------------------------------
# Hand links at the grip: geometry for the figure (and a plain point-to-link distance)
# ----------------------------------------------------------------------------------------------
def link_geoms(wrist_pos, wrist_quat, joints) -> list[dict]:
    """The hand's collision geoms (capsules and boxes; the forearm mesh as its vertex box) at one configuration:
    per geom its link (body) name, type, world centre and rotation, and size."""
    fk = _fk()
    m = fk.model
    xp, xm = fk(np.asarray(wrist_pos, float)[None], np.asarray(wrist_quat, float)[None], np.asarray(joints)[None])
    gp, gr = fk.geom_poses(xp, xm)
    out = []
    for i, g in enumerate(fk.geom_ids):
        kind = int(m.geom_type[g])
        size = m.geom_size[g].copy()
        centre, rot = gp[0, i], gr[0, i]
        if kind == int(mujoco.mjtGeom.mjGEOM_MESH):
            mid = m.geom_dataid[g]
            v = m.mesh_vert[m.mesh_vertadr[mid] : m.mesh_vertadr[mid] + m.mesh_vertnum[mid]]
            lo, hi = v.min(axis=0), v.max(axis=0)
            centre, size, kind = centre + rot @ ((lo + hi) / 2), (hi - lo) / 2, int(mujoco.mjtGeom.mjGEOM_BOX)
        name = "capsule" if kind == int(mujoco.mjtGeom.mjGEOM_CAPSULE) else "box"
        out.append({"link": fk.bodies[fk.geom_body[i]].removeprefix(H.PREFIX), "type": name, "pos": centre,
                    "rot": rot, "size": size})  # fmt: skip
    return out


def point_link_distance(points: np.ndarray, geoms: Sequence[Mapping[str, Any]]) -> np.ndarray:
    """(N, G) distance from each point to each geom's surface (0 inside), vectorised over points."""
    p = np.asarray(points, float)
    out = np.empty((len(p), len(geoms)))
    for j, g in enumerate(geoms):
        q = (p - g["pos"]) @ g["rot"]  # geom frame
        if g["type"] == "capsule":  # segment along z of half-length size[1], radius size[0]
            z = np.clip(q[:, 2], -g["size"][1], g["size"][1])
            d = np.linalg.norm(q - np.stack([np.zeros_like(z), np.zeros_like(z), z], -1), axis=1) - g["size"][0]
        else:
            d = np.linalg.norm(np.maximum(np.abs(q) - g["size"][:3], 0), axis=1)
        out[:, j] = np.maximum(d, 0)
    return out


def contact_points(points: np.ndarray, geoms: Sequence[Mapping[str, Any]], delta: float = 0.01) -> np.ndarray:
    """Per point, the index (into the geoms' distinct links, in order of first appearance) of the nearest link
    within `delta` (Eq. 5.4's delta_i; 1 cm, as in the original authors' implementation), or -1."""
    links = list(dict.fromkeys(g["link"] for g in geoms))
    d = point_link_distance(points, geoms)
    nearest = d.argmin(axis=1)
    link_of = np.array([links.index(g["link"]) for g in geoms])
    return np.where(d[np.arange(len(d)), nearest] < delta, link_of[nearest], -1)


# ----------------------------------------------------------------------------------------------
# Figure 5.3 and MCAP
# ----------------------------------------------------------------------------------------------
def _capsule_lines(g) -> np.ndarray:
    axis = g["rot"][:, 2] * g["size"][1]
    return np.stack([g["pos"] - axis, g["pos"] + axis])


def _box_edges(g) -> list[np.ndarray]:
    s = g["size"][:3]
    c = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * s
    w = g["pos"] + c @ g["rot"].T
    return [w[[a, b]] for a in range(8) for b in range(a + 1, 8) if bin(a ^ b).count("1") == 1]


def figure_demonstrations(demos: pd.DataFrame, views: pd.DataFrame, delta: float = 0.01, max_points: int = 2500):
    """Figure 5.3: per demonstrated grasp the object (its 7 views' clouds, black), the final hand pose (the grip
    placed on the settled object, `settled_grip`; link capsules and boxes in yellow), and the cloud points within
    `delta` of each link -- the points its contact model is learned from -- in a colour per link."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(demos)
    cols = 5
    rows = max(1, math.ceil(n / cols))
    fig = plt.figure(figsize=(3.2 * cols, 3.4 * rows))
    cmap = plt.get_cmap("tab20")
    for k, (_, demo) in enumerate(demos.iterrows()):
        ax = fig.add_subplot(rows, cols, k + 1, projection="3d")
        title = f"{demo['grasp_type_index']} {demo['grasp_type']}"
        if not bool(demo["found"]):
            ax.set_title(title + "\n(not found)", fontsize=8)
            ax.set_axis_off()
            continue
        sub = views[views["grasp_type_index"] == demo["grasp_type_index"]]
        pts = np.concatenate([decode_cloud(v)[0] for _, v in sub.iterrows()]) if len(sub) else np.zeros((0, 3))
        if len(pts) > max_points:
            pts = pts[np.random.default_rng(0).choice(len(pts), max_points, replace=False)]
        pos, quat = settled_grip(demo)
        geoms = link_geoms(pos, quat, demo["grip_joints"])
        near = contact_points(pts, geoms, delta) if len(pts) else np.zeros(0, int)
        ax.scatter(*pts[near < 0].T, s=0.5, c="k", alpha=0.4, depthshade=False)
        links = list(dict.fromkeys(g["link"] for g in geoms))
        for li in np.unique(near[near >= 0]):
            ax.scatter(*pts[near == li].T, s=3, color=cmap(li % 20), depthshade=False, label=links[li])
        for g in geoms:
            if g["link"] == "forearm":
                continue
            if g["type"] == "capsule":
                ax.plot(*_capsule_lines(g).T, color="gold", lw=5 * g["size"][0] / 0.01, alpha=0.8)
            else:
                for e in _box_edges(g):
                    ax.plot(*e.T, color="goldenrod", lw=1)
        centre = np.asarray(demo["object_pos"])
        r = 0.12
        ax.set_xlim(centre[0] - r, centre[0] + r)
        ax.set_ylim(centre[1] - r, centre[1] + r)
        ax.set_zlim(max(centre[2] - 0.02, -0.01), centre[2] + 2 * r - 0.02)
        ax.set_box_aspect((1, 1, 1))
        ax.view_init(elev=25, azim=-60)
        ax.set_title(f"{title}\n{demo['object_id']}", fontsize=8)
        ax.tick_params(labelsize=5)
        if near.max(initial=-1) >= 0:
            ax.legend(fontsize=4, loc="upper left", markerscale=2, handletextpad=0.1)
    fig.suptitle("Training grasps (Figure 5.3): object clouds (black), final hand pose (yellow), contact points per link",
                 fontsize=9)  # fmt: skip
    fig.tight_layout()
    return fig


DEMO_TOPIC_SCHEMA = {
    "title": "pipeline.Demonstration",
    "type": "object",
    "properties": {
        "grasp_type_index": {"type": "integer"},
        "grasp_type": {"type": "string"},
        "object_id": {"type": "string"},
        "scene_id": {"type": "string"},
        "phase": {"type": "string"},
    },
}
POINT_CLOUD_SCHEMA = {
    "title": "foxglove.PointCloud",
    "type": "object",
    "properties": {
        "timestamp": {"type": "object"},
        "frame_id": {"type": "string"},
        "pose": {"type": "object"},
        "point_stride": {"type": "integer"},
        "fields": {"type": "array"},
        "data": {"type": "string", "contentEncoding": "base64"},
    },
}


def write_mcap(
    path: str | Path,
    demos: pd.DataFrame,
    trajectories: Mapping[int, Mapping[str, Any]],
    views: pd.DataFrame | None = None,
    *,
    rate_hz: float = 20.0,
    gap_s: float = 1.0,
    timing: R.Timing | None = None,
    metadata: Mapping[str, str] | None = None,
) -> int:
    """The demonstrations for Foxglove, one after another on the timeline: `/tf` FrameTransforms world -> wrist,
    world -> every hand link (`hand/<link>`, from the joint angles by forward kinematics), world -> object and
    world -> each view's camera; `/joints` (24 angles); `/demo` (type, object, phase: approach / close / lift /
    hold); `/cloud` (foxglove.PointCloud of the 7 views, in the world frame, at the start of each demonstration).
    Needs each found type's trajectory (`Demonstrations.trajectories`).  Returns the number of messages."""
    import base64

    from pipeline.core.io import FRAME_TRANSFORM_SCHEMA, McapLog, foxglove_time, frame_transform
    from pipeline.sim.rollout import JOINTS_SCHEMA

    fk = _fk()
    t = 0
    with McapLog(path, metadata=metadata) as log:
        log.channel("/tf", "foxglove.FrameTransform", FRAME_TRANSFORM_SCHEMA)
        log.channel("/joints", "pipeline.JointState", JOINTS_SCHEMA)
        log.channel("/demo", "pipeline.Demonstration", DEMO_TOPIC_SCHEMA)
        log.channel("/cloud", "foxglove.PointCloud", POINT_CLOUD_SCHEMA)
        for _, demo in demos[demos["found"].astype(bool)].iterrows():
            gi = int(demo["grasp_type_index"])
            if gi not in trajectories:
                continue
            tr = trajectories[gi]
            dt = float(tr["timestep"])
            nstep = len(tr["joints"])
            info = {k: demo[k] for k in ("grasp_type", "object_id", "scene_id")} | {"grasp_type_index": gi}
            if views is not None:
                for _, v in views[views["grasp_type_index"] == gi].iterrows():
                    log.write("/tf", t, frame_transform(t, "world", f"camera_{int(v['view'])}", v["eye"], v["quat"]))
                    pts = decode_cloud(v)[0]
                    msg = {
                        "timestamp": foxglove_time(t),
                        "frame_id": "world",
                        "pose": {"position": {"x": 0, "y": 0, "z": 0}, "orientation": {"x": 0, "y": 0, "z": 0, "w": 1}},
                        "point_stride": 12,
                        "fields": [{"name": a, "offset": 4 * i, "type": 7} for i, a in enumerate("xyz")],  # FLOAT32
                        "data": base64.b64encode(np.ascontiguousarray(pts, np.float32).tobytes()).decode(),
                    }
                    log.write("/cloud", t, msg)
            steps = _phase_steps(timing or R.Timing(), dt)
            bounds = [(0, "approach"), (steps["approach"], "close"), (steps["grip"] + 1, "lift"),
                      (steps["lift_end"] + 1, "hold")]  # fmt: skip
            stride = max(1, int(round(1.0 / (rate_hz * dt))))
            for i in range(0, nstep, stride):
                ts = t + int(i * dt * 1e9)
                for start, phase in bounds:
                    if start <= i < start + stride:
                        log.write("/demo", ts, {**info, "phase": phase})
                wp, wq, joints, op, oq = (np.nan_to_num(np.asarray(tr[k][i], float)) for k in
                                          ("wrist_pos", "wrist_quat", "joints", "object_pos", "object_quat"))  # fmt: skip
                log.write("/tf", ts, frame_transform(ts, "world", "wrist", wp, wq))
                log.write("/tf", ts, frame_transform(ts, "world", "object", op, oq))
                xp, xm = fk(wp[None], wq[None], joints[None])
                for b, name in enumerate(fk.bodies):
                    log.write("/tf", ts, frame_transform(ts, "world", "hand/" + name.removeprefix(H.PREFIX),
                                                         xp[0, b], T.mat_to_quat(xm[0, b])))  # fmt: skip
                log.write("/joints", ts, {"timestamp": foxglove_time(ts), "name": H.JOINTS, "position": joints})
            t += int((nstep * dt + gap_s) * 1e9)
        return log.count
