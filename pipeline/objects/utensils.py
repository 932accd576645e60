"""The recipes of the five utensils of the procedural object set (thesis Section 5.4): fork, spoon, spatula, knife and
scissors, each (rng, variant index) -> (mesh, variant name) like the other classes of `pipeline.objects.recipes`,
whose `RECIPES` table lists them.

They are the classes that stand in a cup of water (`pipeline.objects.classes.IN_WATER_CUP`, Section 5.4), so they
are modelled standing along z, handle down. Fork, spoon and spatula are a flat, slightly bent handle
(`utensil_handle`) with tines, a bowl or a blade on top; the knife a rounded handle and a flat blade; the scissors
two finger rings and shanks, a pivot and the closed blades.
"""

from __future__ import annotations

import numpy as np
import trimesh

from pipeline.objects.primitives import (
    difference,
    ellipsoid,
    intersection,
    prism,
    rotation,
    rounded_box,
    tube,
    union,
    utensil_handle,
)


def _u(rng: np.random.Generator, lo: float, hi: float) -> float:
    """A continuous parameter, uniform in [lo, hi) (the draw of every recipe)."""
    return float(rng.uniform(lo, hi))


def fork(rng, v):
    """A table, dessert or serving fork (the variant cycles): handle, neck and two to four tines."""
    kind = ["table", "dessert", "serving"][v % 3]
    L = _u(rng, 0.17, 0.21) if kind != "dessert" else _u(rng, 0.14, 0.16)
    hl = L * _u(rng, 0.6, 0.66)
    handle = utensil_handle(hl + 0.004, _u(rng, 0.012, 0.018), _u(rng, 0.003, 0.0045), _u(rng, 0.0, 0.004))
    n_tines = [4, 3, 2][v % 3] if kind != "table" else int(rng.integers(3, 5))
    head_w = _u(rng, 0.021, 0.027) if kind != "serving" else _u(rng, 0.018, 0.022)
    head_h = _u(rng, 0.014, 0.02)
    neck = prism([[-0.004, hl - 0.003], [0.004, hl - 0.003], [head_w / 2, hl + head_h], [-head_w / 2, hl + head_h]],
                 0.003)  # fmt: skip
    tl = L - hl - head_h
    gap = head_w / n_tines
    tines = []
    for k in range(n_tines):
        x = -head_w / 2 + gap * (k + 0.5)
        t = rounded_box([min(0.0032, gap * 0.6), 0.0028, tl + 0.002], 0.0008, 1)
        t.apply_translation([x, 0, hl + head_h + tl / 2 - 0.001])
        tines.append(t)
    return union(handle, neck, *tines), kind


def spoon(rng, v):
    """A table, tea or serving spoon or a small ladle: handle and a half-ellipsoid bowl."""
    kind = ["table", "tea", "serving", "ladle_small"][v % 4]
    L = {"table": _u(rng, 0.17, 0.2), "tea": _u(rng, 0.13, 0.15), "serving": _u(rng, 0.2, 0.22),
         "ladle_small": _u(rng, 0.18, 0.215)}[kind]  # fmt: skip
    a = _u(rng, 0.022, 0.03) if kind != "tea" else _u(rng, 0.016, 0.02)  # bowl half-length
    b = a * _u(rng, 0.6, 0.75)
    c = _u(rng, 0.007, 0.011) if kind != "ladle_small" else _u(rng, 0.014, 0.02)
    hl = L - 2 * a + 0.004
    handle = utensil_handle(hl, _u(rng, 0.01, 0.016), _u(rng, 0.0028, 0.004), _u(rng, 0.002, 0.006))
    outer = ellipsoid(b, c, a)
    inner = ellipsoid(b - 0.0022, c - 0.0022, a - 0.0022)
    cut = trimesh.creation.box([3 * b, 2 * c, 3 * a])
    cut.apply_translation([0, -c + 0.0015, 0])  # keep the back half (y < 0.0015)
    bowl = difference(intersection(outer, cut), inner)
    bowl.apply_translation([0, 0.001, L - a])
    return union(handle, bowl), kind


def spatula(rng, v):
    """A turner, slotted turner or scraper: handle and a flat blade."""
    kind = ["turner", "slotted", "scraper"][v % 3]
    L = _u(rng, 0.19, 0.22)
    bl = _u(rng, 0.06, 0.08)
    bw = _u(rng, 0.05, 0.07) if kind != "scraper" else _u(rng, 0.04, 0.055)
    hl = L - bl
    handle = utensil_handle(hl + 0.01, _u(rng, 0.016, 0.022), _u(rng, 0.006, 0.01), 0.0)
    th = _u(rng, 0.0025, 0.0035)
    corner = _u(rng, 0.004, 0.012)
    outline = [[-0.008, hl - 0.005], [0.008, hl - 0.005], [bw / 2, hl + 0.25 * bl], [bw / 2, L - corner],
               [bw / 2 - corner, L], [-bw / 2 + corner, L], [-bw / 2, L - corner], [-bw / 2, hl + 0.25 * bl]]  # fmt: skip
    blade = prism(np.array(outline), th)
    if kind == "slotted":
        n = int(rng.integers(3, 5))
        sw = bw / (2 * n + 1)
        slots = []
        for k in range(n):
            s = trimesh.creation.box([sw * 0.8, th * 4, bl * 0.45])
            s.apply_translation([-bw / 2 + sw * (2 * k + 1.5), 0, hl + 0.55 * bl])
            slots.append(s)
        blade = difference(blade, *slots)
    return union(handle, blade), kind


def knife(rng, v):
    """A chef's, paring, butter or bread knife: rounded handle and a flat blade."""
    kind = ["chef", "paring", "butter", "bread"][v % 4]
    L = {"chef": _u(rng, 0.2, 0.22), "paring": _u(rng, 0.16, 0.19), "butter": _u(rng, 0.17, 0.2),
         "bread": _u(rng, 0.2, 0.22)}[kind]  # fmt: skip
    hl = _u(rng, 0.085, 0.105)
    hw, ht = _u(rng, 0.016, 0.022), _u(rng, 0.01, 0.016)
    handle = rounded_box([hw, ht, hl], _u(rng, 0.003, 0.005), 2)
    handle.apply_translation([0, 0, hl / 2])
    bh = {"chef": _u(rng, 0.03, 0.04), "paring": _u(rng, 0.016, 0.022), "butter": _u(rng, 0.015, 0.02),
          "bread": _u(rng, 0.022, 0.028)}[kind]  # fmt: skip
    bl = L - hl
    spine = -hw / 2 + 0.002
    tip = [[spine, L]] if kind != "butter" else [[spine + 0.4 * bh, L], [spine + 0.8 * bh, L - 0.01]]
    outline = [[spine, hl - 0.004], [spine + bh, hl - 0.004], [spine + bh, hl + 0.5 * bl], *tip, [spine, L - 0.01]]
    blade = prism(np.array(outline), _u(rng, 0.002, 0.0028))
    return union(handle, blade), kind


def scissors(rng, v):
    """Office or kitchen scissors, closed: two finger rings and shanks, a pivot, the blades."""
    kind = ["office", "kitchen"][v % 2]
    bl = _u(rng, 0.08, 0.11) if kind == "office" else _u(rng, 0.09, 0.11)
    bw = _u(rng, 0.014, 0.02)
    th = _u(rng, 0.004, 0.006)
    ring_r = _u(rng, 0.012, 0.016)
    ring_t = _u(rng, 0.0032, 0.0045)
    z_p = 2 * ring_r + 0.03  # pivot height
    blades = prism([[-bw / 2, z_p - 0.01], [bw / 2, z_p - 0.01], [bw * 0.15, z_p + bl], [-bw * 0.15, z_p + bl]], th)
    pivot = trimesh.creation.cylinder(radius=0.0055, height=th * 1.6, sections=16)
    pivot.apply_transform(rotation([1, 0, 0], np.pi / 2))
    pivot.apply_translation([0, 0, z_p])
    parts = [blades, pivot]
    for k, sx in enumerate((-1, 1)):
        rr = ring_r * (1.0 if k == 0 else _u(rng, 1.0, 1.35))
        ring = trimesh.creation.torus(rr, ring_t, major_sections=24, minor_sections=10)
        ring.apply_transform(rotation([1, 0, 0], np.pi / 2))
        ring.apply_scale([1.0, th / (2 * ring_t) * 1.2, 1.0])
        cx, cz = sx * (rr * 0.9), rr + ring_t
        ring.apply_translation([cx, 0, cz])
        shank = tube(np.array([[cx * 0.5, 0, cz + rr * 0.9], [sx * 0.003, 0, z_p - 0.005]]), rx=ring_t,
                     ry=th / 2, sections=10)  # fmt: skip
        parts += [ring, shank]
    return union(*parts), kind
