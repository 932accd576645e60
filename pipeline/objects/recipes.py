"""The 20 class recipes of the procedural object set (thesis Section 5.4, Figure 5.7): (rng, variant) -> mesh.

One short function per class of Section 5.4, in the order of its list; the five utensils that stand in a cup of
water (fork, spoon, spatula, knife, scissors) are in pipeline.objects.utensils, the shared geometry in
pipeline.objects.primitives. `RECIPES` is the table of all 20, `generate` makes one object from it.

Each class has several templates (variants: the index cycles through them, so every template appears) and
continuous parameters drawn from the seeded generator (radii, heights, wall thickness, handle shapes, aspect
ratios), so objects of one class are different shapes, not one template rescaled. Conventions (docs/objects.md):
metres, z up, upright (stable) pose; utensils stand along z, handle down (they stand in a cup of water, 5.4).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import trimesh

from pipeline.objects import utensils
from pipeline.objects.classes import CLASSES, THESIS_COUNTS, WEIGHT_RANGES_G
from pipeline.objects.meshes import MeshError, check_as_loaded, check_mesh, to_object_frame
from pipeline.objects.primitives import (
    SECTIONS,
    difference,
    hull,
    lip_ring,
    offset_inward,
    pour_lip,
    rotation,
    rounded_box,
    side_handle,
    smooth_profile,
    solid_of_revolution,
    tube,
    union,
    vessel,
)


def _u(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(rng.uniform(lo, hi))


# ----------------------------------------------------------------------------------------------
# The 20 class recipes: (rng, variant index) -> (mesh, variant name)
# ----------------------------------------------------------------------------------------------
def _bottle(rng, v):
    kind = ["water", "wine", "soda", "flask", "sauce"][v % 5]
    H = _u(rng, 0.17, 0.22) if kind != "sauce" else _u(rng, 0.14, 0.18)
    R = _u(rng, 0.028, 0.036) if kind != "sauce" else _u(rng, 0.032, 0.042)
    rn = _u(rng, 0.010, 0.015)
    cap_h = _u(rng, 0.012, 0.022)
    neck_top = H - cap_h
    if kind == "wine":
        zs, rs = [0, 0.01, 0.55 * H, 0.68 * H, 0.75 * H, neck_top], [R * 0.95, R, R, 0.6 * R, rn * 1.1, rn]
    elif kind == "soda":
        w = _u(rng, 0.8, 0.9)
        zs = [0, 0.01, 0.25 * H, 0.45 * H, 0.62 * H, 0.8 * H, neck_top]
        rs = [R * 0.9, R, R, w * R, R, 0.55 * R, rn]
    elif kind == "sauce":
        zs, rs = [0, 0.01, 0.5 * H, 0.75 * H, 0.85 * H, neck_top], [R * 0.95, R, R * 0.98, 0.6 * R, rn * 1.2, rn]
    else:  # water / flask: rounded shoulder
        sh = _u(rng, 0.55, 0.7)
        zs, rs = [0, 0.012, sh * H, (sh + 0.12) * H, 0.85 * H, neck_top], [R * 0.9, R, R, 0.7 * R, rn * 1.15, rn]
    z, r = smooth_profile(zs, rs, 48)
    body = solid_of_revolution(z, r)
    cap = solid_of_revolution(*smooth_profile([neck_top - 0.004, H], [rn + 0.0015, rn + 0.0012], 4))
    cap.apply_transform(rotation([0, 0, 1], math.pi / SECTIONS))  # off the body's meridians (see lip_ring)
    mesh = union(body, cap)
    if kind == "flask":  # flattened section
        mesh.apply_scale([1.0, _u(rng, 0.55, 0.75), 1.0])
    return mesh, kind


def _bowl(rng, v):
    kind = ["round", "conical", "straight", "footed"][v % 4]
    R = _u(rng, 0.06, 0.1)
    H = _u(rng, 0.45, 0.75) * R
    rb = _u(rng, 0.35, 0.55) * R
    if kind == "round":
        zs, rs = [0, 0.2 * H, 0.6 * H, H], [rb, rb + 0.45 * (R - rb), rb + 0.85 * (R - rb), R]
    elif kind == "conical":
        zs, rs = [0, H], [rb, R]
    elif kind == "straight":
        zs, rs = [0, 0.15 * H, H], [rb * 1.3, R * 0.95, R]
    else:
        f = _u(rng, 0.008, 0.015)
        zs, rs = [0, f, f + 0.001, f + 0.3 * H, H], [rb * 0.9, rb * 0.9, rb, rb + 0.6 * (R - rb), R]
    z, r = smooth_profile(zs, rs, 32)
    outer, cavity = vessel(z, r, _u(rng, 0.003, 0.005), _u(rng, 0.004, 0.008))
    return difference(outer, cavity), kind


def _can(rng, v):
    kind = ["soda", "tin", "slim", "food_ribbed"][v % 4]
    if kind == "soda":
        R, H = _u(rng, 0.031, 0.034), _u(rng, 0.11, 0.125)
        zs, rs = [0, 0.004, 0.012, 0.85 * H, 0.97 * H, H], [R * 0.85, R * 0.95, R, R, 0.84 * R, 0.83 * R]
    elif kind == "slim":
        R, H = _u(rng, 0.026, 0.029), _u(rng, 0.13, 0.16)
        zs, rs = [0, 0.004, 0.01, 0.9 * H, 0.97 * H, H], [R * 0.85, R * 0.95, R, R, 0.86 * R, 0.85 * R]
    else:
        R, H = _u(rng, 0.036, 0.05), _u(rng, 0.06, 0.125)
        zs, rs = [0, 0.003, 0.006, H - 0.006, H - 0.003, H], [R * 0.96, R * 1.02, R, R, R * 1.02, R * 0.96]
    z, r = smooth_profile(zs, rs, 48)
    if kind == "food_ribbed":  # shallow beads rolled into the wall
        n_rib = int(rng.integers(3, 7))
        band = (z > 0.012) & (z < H - 0.012)
        r = np.where(band, r - 0.0012 * np.sin(np.pi * n_rib * (z - 0.012) / (H - 0.024)) ** 2, r)
    return solid_of_revolution(z, r), kind


def _box(rng, v):
    kind = ["sharp", "rounded", "lidded", "carton", "flat"][v % 5]
    a = _u(rng, 0.035, 0.09)
    b = _u(rng, max(a, 0.05), 0.16)
    c = _u(rng, 0.04, 0.2)
    if kind == "flat":  # a chocolate box lying flat
        a, b, c = _u(rng, 0.07, 0.12), _u(rng, 0.12, 0.2), _u(rng, 0.02, 0.045)
    size = np.array([b, a, c])
    if kind == "sharp":
        m = rounded_box(size, 0.0015, 1)
    elif kind in ("rounded", "flat"):
        m = rounded_box(size, _u(rng, 0.004, 0.012), 2)
    elif kind == "lidded":
        lid_h = _u(rng, 0.012, 0.03)
        base = rounded_box(size - [0, 0, lid_h * 0.5], 0.002, 1)
        lid = rounded_box([b + 0.003, a + 0.003, lid_h], 0.002, 1)
        lid.apply_translation([0, 0, (c - lid_h) / 2])
        base.apply_translation([0, 0, -lid_h * 0.25])
        m = union(base, lid)
    else:  # carton with a gable top
        gable = _u(rng, 0.015, 0.03)
        body = rounded_box(size, 0.002, 1)
        ridge = hull(np.array([[sx * b / 2, sy * a / 2, c / 2 - 0.001] for sx in (-1, 1) for sy in (-1, 1)]
                              + [[sx * b / 2, 0, c / 2 + gable] for sx in (-1, 1)]))  # fmt: skip
        fin = rounded_box([b, 0.004, 0.012], 0.001, 1)
        fin.apply_translation([0, 0, c / 2 + gable + 0.004])
        m = union(body, ridge, fin)
    return m, kind


def _cup(rng, v):
    kind = ["paper", "tumbler", "plastic", "stemless"][v % 4]
    if kind == "paper":
        rt, rb, H = _u(rng, 0.035, 0.045), _u(rng, 0.023, 0.03), _u(rng, 0.08, 0.12)
        zs, rs, wall, bot = [0, H], [rb, rt], 0.0025, 0.004
    elif kind == "tumbler":
        rt, H = _u(rng, 0.03, 0.04), _u(rng, 0.08, 0.14)
        zs, rs, wall, bot = [0, H], [rt * _u(rng, 0.85, 1.0), rt], 0.003, _u(rng, 0.008, 0.015)
    elif kind == "plastic":
        rt, rb, H = _u(rng, 0.04, 0.048), _u(rng, 0.025, 0.03), _u(rng, 0.09, 0.125)
        zs, rs, wall, bot = [0, 0.6 * H, H], [rb, rb + 0.55 * (rt - rb), rt], 0.0025, 0.004
    else:
        rt, H = _u(rng, 0.035, 0.042), _u(rng, 0.09, 0.12)
        zs, rs, wall, bot = [0, 0.2 * H, 0.7 * H, H], [0.7 * rt, rt * 1.02, rt * 1.05, rt * 0.9], 0.003, 0.006
    z, r = smooth_profile(zs, rs, 32)
    outer, cavity = vessel(z, r, wall, bot)
    lip = lip_ring(rs[-1] - wall / 2, wall * 0.9, H - wall, SECTIONS)
    return difference(union(outer, lip), cavity), kind


def _mug_body(rng, kind, R, H):
    if kind == "straight":
        return [0, 0.004, H], [R * 0.95, R, R]
    if kind == "barrel":
        return [0, 0.004, 0.5 * H, H], [R * 0.88, R * 0.9, R * 1.06, R * 0.92]
    if kind == "tapered":
        return [0, 0.004, H], [R * 0.78, R * 0.8, R * 1.05]
    return [0, 0.004, 0.3 * H, H], [R * 1.0, R * 1.02, R * 1.0, R * 0.85]  # bulged bottom


def _mug(rng, v):
    body = ["straight", "barrel", "tapered", "bulged"][v % 4]
    handle = ["C", "D", "ear"][(v // 4 + v) % 3]
    R, H = _u(rng, 0.035, 0.045), _u(rng, 0.08, 0.115)
    zs, rs = _mug_body(rng, body, R, H)
    z, r = smooth_profile(zs, rs, 32)
    outer, cavity = vessel(z, r, _u(rng, 0.0035, 0.005), _u(rng, 0.006, 0.01))
    x0 = float(np.interp(0.6 * H, z, r))
    if handle == "ear":
        zt, zb, reach = 0.85 * H, 0.45 * H, _u(rng, 0.018, 0.024)
    else:
        zt, zb, reach = _u(rng, 0.78, 0.88) * H, _u(rng, 0.15, 0.3) * H, _u(rng, 0.022, 0.032)
    h = side_handle(handle, x0, zt, zb, reach, _u(rng, 0.005, 0.0075), _u(rng, 0.6, 1.0))
    return difference(union(outer, h), cavity), f"{body}_{handle}"


def _pan(rng, v):
    kind = ["sauce", "fry", "milk"][v % 3]
    R = _u(rng, 0.055, 0.07)
    H = _u(rng, 0.045, 0.07) if kind != "fry" else _u(rng, 0.03, 0.045)
    flare = 1.0 if kind == "sauce" else _u(rng, 1.1, 1.25)
    z, r = smooth_profile([0, 0.006, H], [R / flare * 0.97, R / flare, R], 24)
    outer, cavity = vessel(z, r, 0.003, 0.004)
    L = min(_u(rng, 0.07, 0.1), 0.215 - 2 * R)
    tilt = math.radians(_u(rng, 5, 25))
    s = np.linspace(0, 1, 16)
    x_start = R - 0.012
    path = np.c_[x_start + s * L * math.cos(tilt), np.zeros_like(s), 0.8 * H + s * L * math.sin(tilt)]
    rad = np.linspace(_u(rng, 0.006, 0.008), _u(rng, 0.008, 0.011), 16)
    handle = tube(path, rx=rad, ry=rad * _u(rng, 0.45, 0.7), sections=14)
    mesh = difference(union(outer, handle), cavity)
    if kind == "milk":  # pouring lip
        mesh = pour_lip(mesh, H, _u(rng, 0.006, 0.01), direction=np.pi)
    return mesh, kind


def _shaker(rng, v):
    kind = ["cylinder", "waisted", "dome", "hourglass", "square"][v % 5]
    R, H = _u(rng, 0.017, 0.026), _u(rng, 0.07, 0.11)
    if kind == "square":
        body = rounded_box([2 * R, 2 * R, 0.75 * H], _u(rng, 0.003, 0.006), 2)
        body.apply_translation([0, 0, 0.375 * H])
        cap = solid_of_revolution(*smooth_profile([0.75 * H - 0.002, 0.9 * H, H], [R * 0.9, R * 0.85, R * 0.5], 16))
        return union(body, cap), kind
    if kind == "cylinder":
        zs, rs = [0, 0.003, 0.75 * H, 0.76 * H, H - 0.004, H], [R * 0.95, R, R, R * 1.04, R * 1.04, R * 0.9]
    elif kind == "waisted":
        zs, rs = [0, 0.004, 0.45 * H, 0.8 * H, H], [R * 1.05, R * 1.08, R * 0.82, R, R * 0.7]
    elif kind == "dome":
        zs, rs = [0, 0.004, 0.65 * H, 0.85 * H, H], [R, R, R * 1.02, R * 0.8, R * 0.25]
    else:
        zs, rs = [0, 0.004, 0.5 * H, H - 0.004, H], [R * 1.1, R * 1.1, R * 0.7, R * 1.0, R * 0.95]
    z, r = smooth_profile(zs, rs, 32)
    return solid_of_revolution(z, r), kind


def _plate(rng, v):
    kind = ["dinner", "soup", "side", "footed"][v % 4]
    R = _u(rng, 0.095, 0.11) if kind in ("dinner", "soup") else _u(rng, 0.075, 0.095)
    H = _u(rng, 0.03, 0.042) if kind == "soup" else _u(rng, 0.016, 0.026)
    rw = _u(rng, 0.55, 0.7) * R  # the well
    if kind == "footed":
        f = 0.006
        zs, rs = [0, f, f + 0.001, 0.6 * H, H], [rw * 0.7, rw * 0.7, rw * 0.8, rw + 0.1 * R, R]
    else:
        zs, rs = [0, 0.35 * H, 0.8 * H, H], [rw * 0.8, rw, rw + 0.6 * (R - rw), R]
    z, r = smooth_profile(zs, rs, 28)
    outer, cavity = vessel(z, r, _u(rng, 0.004, 0.006), _u(rng, 0.004, 0.006))
    return difference(outer, cavity), kind


def _teapot(rng, v):
    kind = ["round", "cylinder", "squat", "tall"][v % 4]
    R = _u(rng, 0.05, 0.065)
    H = {"round": 1.6 * R, "cylinder": 1.7 * R, "squat": 1.2 * R, "tall": 2.1 * R}[kind] * _u(rng, 0.9, 1.05)
    if kind == "cylinder":
        zs, rs = [0, 0.006, 0.85 * H, H], [0.9 * R, R, R, 0.5 * R]
    elif kind == "tall":
        zs, rs = [0, 0.006, 0.4 * H, 0.85 * H, H], [0.75 * R, 0.8 * R, R, 0.7 * R, 0.45 * R]
    else:
        zs, rs = [0, 0.006, 0.4 * H, 0.8 * H, H], [0.65 * R, 0.72 * R, R, 0.8 * R, 0.45 * R]
    z, r = smooth_profile(zs, rs, 40)
    body = solid_of_revolution(z, r)
    knob = solid_of_revolution(*smooth_profile([H - 0.003, H + 0.006, H + 0.016], [0.009, 0.006, 0.001], 10))
    # spout: a tapered tube from inside the body, curving up and out on the -x side
    zs0 = _u(rng, 0.25, 0.4) * H
    x0 = -float(np.interp(zs0, z, r)) + 0.012
    sl = _u(rng, 0.055, 0.075)
    s = np.linspace(0, 1, 16)
    path = np.c_[x0 - sl * 0.75 * np.sin(s * np.pi / 2), np.zeros(16), zs0 + 1.1 * sl * s**1.3]
    spout = tube(path, rx=np.linspace(_u(rng, 0.012, 0.016), _u(rng, 0.005, 0.007), 16), sections=14)
    xh = float(np.interp(0.6 * H, z, r))
    handle = side_handle(["C", "D"][v % 2], xh, 0.85 * H, 0.3 * H, _u(rng, 0.025, 0.035),
                          _u(rng, 0.0055, 0.008), _u(rng, 0.6, 1.0))  # fmt: skip
    return union(body, knob, spout, handle), kind


def _teacup(rng, v):
    kind = ["classic", "tulip", "bowl"][v % 3]
    R, H = _u(rng, 0.038, 0.048), _u(rng, 0.05, 0.07)
    rf = _u(rng, 0.45, 0.6) * R
    f = _u(rng, 0.004, 0.007)
    if kind == "classic":
        zs, rs = [0, f, f + 0.001, 0.4 * H, H], [rf, rf, rf * 1.05, 0.85 * R, R]
    elif kind == "tulip":
        zs, rs = [0, f, f + 0.001, 0.45 * H, 0.8 * H, H], [rf, rf, rf * 1.05, 0.9 * R, 0.9 * R, R]
    else:
        zs, rs = [0, f, f + 0.001, 0.25 * H, H], [rf, rf, rf * 1.1, 0.85 * R, R]
    z, r = smooth_profile(zs, rs, 32)
    outer, cavity = vessel(z, r, _u(rng, 0.0025, 0.0035), f + 0.003)
    x0 = float(np.interp(0.6 * H, z, r))
    h = side_handle(["ear", "C"][v % 2], x0, 0.88 * H, 0.35 * H, _u(rng, 0.015, 0.022),
                     _u(rng, 0.0035, 0.005), _u(rng, 0.5, 0.8))  # fmt: skip
    return difference(union(outer, h), cavity), kind


def _ball(rng, v):
    kind = ["tennis", "soft"][v % 2]
    r = _u(rng, 0.032, 0.0345)
    m = trimesh.creation.icosphere(subdivisions=3, radius=r)
    if kind == "soft":  # a slightly squashed, softer ball
        m.apply_scale([1.0, 1.0, _u(rng, 0.93, 0.98)])
    return m, kind


def _dustpan(rng, v):
    W, D = _u(rng, 0.16, 0.2), _u(rng, 0.12, 0.15)
    wall_h, th = _u(rng, 0.035, 0.05), 0.003
    base = hull([[-W / 2, 0, 0], [W / 2, 0, 0], [-W / 2, D, 0], [W / 2, D, 0],
                 [-W / 2, 0, th], [W / 2, 0, th], [-W / 2, D, th + 0.006], [W / 2, D, th + 0.006]])  # fmt: skip
    back = rounded_box([W, th * 1.5, wall_h], 0.001, 1)
    back.apply_translation([0, D - th, wall_h / 2])
    sides = []
    for sx in (-1, 1):
        x = sx * (W / 2 - th / 2)
        sides.append(hull([[x - th / 2, 0.02, 0], [x + th / 2, 0.02, 0], [x - th / 2, D, 0], [x + th / 2, D, 0],
                           [x - th / 2, D, wall_h], [x + th / 2, D, wall_h]]))  # fmt: skip
    hl = min(_u(rng, 0.05, 0.07), 0.215 - D)
    s = np.linspace(0, 1, 10)
    path = np.c_[np.zeros(10), D - 0.01 + s * hl, 0.6 * wall_h + s * hl * 0.25]
    handle = tube(path, rx=0.009, ry=0.007, sections=12)
    m = union(base, back, *sides, handle)
    return m, "hand"


def _funnel(rng, v):
    kind = ["kitchen", "wide", "long_stem"][v % 3]
    Rm = _u(rng, 0.05, 0.07) if kind != "wide" else _u(rng, 0.07, 0.085)
    hc = _u(rng, 0.045, 0.07)
    rs = _u(rng, 0.006, 0.01)
    ls = _u(rng, 0.03, 0.05) if kind != "long_stem" else _u(rng, 0.06, 0.08)
    wall = 0.0025
    # resting on its wide mouth (stable), stem up; open at both ends
    rim = 0.004
    zs = [0, rim, hc, hc + 0.01, hc + ls]
    rr = [Rm, Rm, rs * 1.6, rs, rs * 0.92]
    z, r = smooth_profile(zs, rr, 36)
    outer = solid_of_revolution(z, r)
    zi, ri = offset_inward(z, r, wall)
    zi = np.concatenate([[-0.01], zi[1:-1], [z[-1] + 0.01]])
    ri = np.concatenate([[ri[1]], ri[1:-1], [ri[-2]]])
    cavity = solid_of_revolution(zi, np.maximum(ri, 0.002))
    lip = lip_ring(Rm - wall / 2, wall * 1.2, wall * 1.2, SECTIONS)
    mesh = difference(union(outer, lip), cavity)
    mesh.apply_translation([0, 0, -mesh.bounds[0, 2]])
    return mesh, kind


def _jug(rng, v):
    kind = ["milk", "pitcher", "cream", "bulb"][v % 4]
    R = _u(rng, 0.04, 0.055)
    H = {"milk": _u(rng, 0.14, 0.19), "pitcher": _u(rng, 0.15, 0.2), "cream": _u(rng, 0.08, 0.11),
         "bulb": _u(rng, 0.12, 0.16)}[kind]  # fmt: skip
    if kind == "pitcher":
        zs, rs = [0, 0.005, H], [0.9 * R, R, 0.85 * R]
    elif kind == "bulb":
        zs, rs = [0, 0.005, 0.35 * H, 0.75 * H, H], [0.8 * R, 0.85 * R, R, 0.6 * R, 0.7 * R]
    else:
        zs, rs = [0, 0.005, 0.4 * H, 0.8 * H, H], [0.85 * R, 0.9 * R, R, 0.82 * R, 0.9 * R]
    z, r = smooth_profile(zs, rs, 36)
    outer, cavity = vessel(z, r, 0.003, 0.005)
    x0 = float(np.interp(0.6 * H, z, r))
    h = side_handle(["D", "C"][v % 2], x0, 0.9 * H, 0.35 * H, _u(rng, 0.025, 0.035), _u(rng, 0.006, 0.009),
                     _u(rng, 0.5, 0.8))  # fmt: skip
    mesh = difference(union(outer, h), cavity)
    return pour_lip(mesh, H, _u(rng, 0.008, 0.014), direction=np.pi), kind


RECIPES: dict[str, Callable[[np.random.Generator, int], tuple[trimesh.Trimesh, str]]] = {
    "bottle": _bottle, "bowl": _bowl, "can": _can, "box": _box, "cup": _cup, "mug": _mug, "pan": _pan,
    "shaker": _shaker, "plate": _plate, "fork": utensils.fork, "spoon": utensils.spoon,
    "spatula": utensils.spatula, "knife": utensils.knife, "teapot": _teapot, "teacup": _teacup, "ball": _ball,
    "dustpan": _dustpan, "scissors": utensils.scissors, "funnel": _funnel, "jug": _jug,
}  # fmt: skip
assert set(RECIPES) == set(CLASSES) == set(WEIGHT_RANGES_G) == set(THESIS_COUNTS)


def generate(class_name: str, index: int, seed: int, max_extent: float = 0.225, attempts: int = 5):
    """One procedural object: (mesh in the object frame, variant). Deterministic in (class, index, seed).

    Variant templates cycle with `index` (every template appears), continuous parameters come from the seed.
    A recipe whose boolean result is not a valid solid is retried with the next sub-seed.
    """
    recipe = RECIPES[class_name]
    last: Exception | None = None
    for attempt in range(attempts):
        rng = np.random.default_rng([seed, attempt])
        try:
            mesh, variant = recipe(rng, index)
            mesh = to_object_frame(mesh)
            ext = float(np.max(mesh.extents))
            if ext > max_extent:  # keep the reference size inside the box (rare: long utensils)
                mesh.apply_scale(max_extent / ext * 0.999)
                mesh = to_object_frame(mesh)
            check_mesh(mesh, max_extent)
            if mesh.body_count != 1:
                raise MeshError(f"{mesh.body_count} disconnected bodies")
            check_as_loaded(mesh)  # what a reader of mesh.obj sees: one watertight body
            return mesh, variant
        except (MeshError, ValueError) as err:
            last = err
    raise MeshError(f"{class_name} #{index}: no valid mesh after {attempts} attempts: {last}")
