"""The ten grasp types of the pipeline (thesis Section 5.2.5, Figure 5.3): `GRASP_TYPES`, index 0-9.

Section 5.2.5: GM "was trained with ten example grasps, as shown in Figure 5.3".  The thesis's ten grasps were
demonstrated by a person on a real hand; here (docs/architecture.md sections 2.2 item 3 and 6.6) the scripted
demonstrator (`pipeline.grasping.generative.demonstration`) finds them in the simulator.

`GRASP_TYPES` is THE list of grasp types of the pipeline (index 0-9, the `grasp_type_index` of every later table;
`grasp_type(i or name)`, `grasp_types_table()` with `GRASP_TYPE_SCHEMA`): each a parameterised strategy -- a
preshape of the 20 actuator targets for the approach, the closing targets, how the hand approaches the object (from
the side or from above, aimed at the object's axis, its top, its handle or its rim), ranges for its free parameters
(`PARAMS`: approach azimuth/elevation relative to the object, height on the object, depth/standoff, wrist roll,
offsets along and across the fingers, closing strength), the hand links that must (and must not) touch the object
for the grasp to be of this type, and the object sizes it suits.  `pipeline.grasping.generative.grasp_strategy` turns a type
and its parameters into waypoints on a settled object.

Hand geometry at the preshapes (tool points, closing axes) comes from the hand's forward kinematics (`hand_fk`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
import pyarrow as pa

from pipeline.sim import hand as H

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
    fk = hand_fk()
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


def hand_fk() -> H.HandFK:
    """The hand's forward kinematics (`hand.HandFK`), built once and shared."""
    if not _FK_CACHE:
        _FK_CACHE.append(H.HandFK())
    return _FK_CACHE[0]
