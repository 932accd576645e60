"""Vocabulary growth experiments (thesis Sections 3.4.1-3.4.3, Figures 3.10-3.12).

For a growing number of units (classes, objects of one class, views of one object) a vocabulary is learned
from the unit's training shapes, and three things are recorded: the number of parts per layer (Figure 3.x.a),
the mean MDL value (Eq. 3.4, lower is better) of the `top_parts` best parts (3.x.b), and the mean inference time
per test image, layer-1 extraction included (3.x.c). Each is drawn against the thesis's linear baseline: "the
1-unit data point ... linearly scaling (multiplying) it up to 30 units" (Section 3.4.1), i.e.
baseline(n) = value(n0) * n / n0 with n0 the smallest unit measured (n0 = 1 by default); for a layer's part
count, n0 is the first unit at which that layer exists.

Data (thesis -> here):
- classes (3.4.1: 30 MPEG-7 classes, 5 shapes each): the 10 animal classes, then the 20 object-silhouette classes
  when those are used (up to 30), `images_per_class` training shapes per class.
- objects (3.4.2: up to 30 apple logos): n distinct objects of `object_class` (one canonical view each) from the
  object silhouettes; without them, n distinct training images of `animal_class` (each animal picture is a
  different object of its class).
- views (3.4.3: views of one mug): n views of the first `object_class` object, spread evenly over its views;
  without object silhouettes, a stand-in: one `animal_class` image under n in-plane rotations 360/30 degrees apart,
  labelled `animals-rotations (stand-in)` in every output.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa

EXPERIMENTS = ("classes", "objects", "views")
STAND_IN_VIEWS = "animals-rotations (stand-in)"
MAX_UNITS = 30  # the thesis's x-axis runs to 30 units

GROWTH_SCHEMA = pa.schema(
    [
        ("experiment", pa.string()),
        ("source", pa.string()),
        ("unit", pa.int32()),
        ("layer", pa.int32()),  # vocabulary layer of n_parts; 0 = all layers together
        ("n_parts", pa.float64()),  # (a) vocabulary size
        ("n_parts_baseline", pa.float64()),
        ("mdl_top", pa.float64()),  # (b) mean Eq. 3.4 value of the best `top_parts` parts (per unit, repeated)
        ("mdl_top_baseline", pa.float64()),
        ("inference_ms", pa.float64()),  # (c) mean inference time per test image (per unit, repeated)
        ("inference_baseline_ms", pa.float64()),
        ("n_train", pa.int32()),
        ("n_test", pa.int32()),
    ]
)


@dataclass
class Unit:
    """One point of a growth curve: the training and test images of n units."""

    n: int
    train: np.ndarray  # N x H x W uint8
    test: np.ndarray
    names: list[str] = field(default_factory=list)


def rotate(image: np.ndarray, degrees: float) -> np.ndarray:
    """In-plane rotation about the image centre (nearest neighbour keeps the silhouette binary)."""
    import cv2

    from pipeline.shapes.datasets import rotate as rotate_images

    return rotate_images(image[None], np.radians([float(degrees)]), cv2.INTER_NEAREST)[0]


def _pick(rng: np.random.Generator, idx: np.ndarray, n: int) -> np.ndarray:
    return np.sort(rng.choice(idx, size=min(n, len(idx)), replace=False))


def class_units(
    meta: pd.DataFrame, images: np.ndarray, units: Sequence[int], per_class: int, n_test: int, rng: np.random.Generator
) -> list[Unit]:
    """Section 3.4.1: the first n classes (in `meta`'s class order of first appearance, animals first)."""
    order = list(dict.fromkeys(meta["class_name"]))
    train_pick = {
        c: _pick(rng, np.flatnonzero((meta.class_name == c) & (meta.split == "train")), per_class) for c in order
    }
    out = []
    for n in sorted({min(u, len(order)) for u in units}):
        names = order[:n]
        tr = np.concatenate([train_pick[c] for c in names])
        pool = np.flatnonzero(meta.class_name.isin(names) & (meta.split == "test"))
        out.append(Unit(n, images[tr], images[_pick(rng, pool, n_test)], names))
    return out


def object_units(
    meta: pd.DataFrame, images: np.ndarray, units: Sequence[int], cls: str, n_test: int, rng: np.random.Generator
) -> list[Unit]:
    """Section 3.4.2: n distinct objects of one class. With `object_id`, one view per object (its first train
    row); without, each training image of the class is its own object."""
    rows = meta[(meta.class_name == cls) & (meta.split == "train")]
    if rows.empty:
        raise ValueError(f"no training images of class {cls!r}")
    if "object_id" in rows:
        rows = rows.groupby("object_id", sort=True).head(1)
    idx = rng.permutation(rows.index.to_numpy())
    pool = np.flatnonzero((meta.class_name == cls) & (meta.split == "test"))
    if len(pool) == 0:
        # a class whose every object is a training object (small profiles): time inference on the views of
        # the objects no unit learns from, else on all of them (the test images only time inference)
        unused = (
            ~meta.index.isin(idx[: max(units)])
            if "object_id" not in rows
            else ~meta.object_id.isin(meta.loc[idx[: max(units)], "object_id"])
        )
        pool = np.flatnonzero((meta.class_name == cls) & unused)
        if len(pool) == 0:
            pool = np.flatnonzero(meta.class_name == cls)
    test = images[_pick(rng, pool, n_test)]
    return [Unit(n, images[np.sort(idx[:n])], test) for n in sorted({min(u, len(idx)) for u in units})]


def view_units(
    meta: pd.DataFrame, images: np.ndarray, units: Sequence[int], cls: str, n_test: int, rng: np.random.Generator
) -> list[Unit]:
    """Section 3.4.3: n views of one object, spread evenly over its training views; test = its other views."""
    rows = meta[meta.class_name == cls]
    if rows.empty or "object_id" not in rows:
        raise ValueError(f"views need object silhouettes of class {cls!r} with an object_id column")
    obj = sorted(rows.object_id.unique())[0]
    mine = rows[rows.object_id == obj].sort_values(["view_azimuth", "view_elevation"])
    tr = mine[mine.split == "train"].index.to_numpy()
    te = mine[mine.split == "test"].index.to_numpy()
    if len(te) == 0:  # every view was a training view: hold out every other one
        tr, te = tr[::2], tr[1::2]
    test = images[_pick(rng, te, n_test)]
    out = []
    for n in sorted({min(u, len(tr)) for u in units}):
        pick = tr[np.unique(np.linspace(0, len(tr) - 1, n).round().astype(int))]
        out.append(Unit(n, images[pick], test))
    return out


def rotation_units(
    meta: pd.DataFrame, images: np.ndarray, units: Sequence[int], cls: str, n_test: int, rng: np.random.Generator
) -> list[Unit]:
    """The views stand-in without object silhouettes: one image of `cls`, n in-plane rotations 12 degrees apart
    (30 views = a full turn); test = the same image at random angles."""
    idx = np.flatnonzero((meta.class_name == cls) & (meta.split == "train"))
    if len(idx) == 0:
        raise ValueError(f"no training images of class {cls!r}")
    base = images[idx[0]]
    step = 360.0 / MAX_UNITS
    test = np.stack([rotate(base, a) for a in rng.uniform(0, 360, size=n_test)])
    return [
        Unit(n, np.stack([rotate(base, step * i) for i in range(n)]), test)
        for n in sorted({min(u, MAX_UNITS) for u in units})
    ]


def select_units(
    experiment: str,
    meta: pd.DataFrame,
    images: np.ndarray,
    params: Mapping[str, Any],
    use_objects: bool,
    rng: np.random.Generator,
    warn: Callable[[str], None] | None = None,
) -> tuple[str, list[Unit]]:
    """The units of one experiment and the name of their source (see the module docstring for which data).

    `params` is the `chop_eval.growth` config section; `meta`, `images` the animals, followed by the object
    silhouettes when `use_objects` (`pipeline.shapes.datasets.combine_shapes`). `warn` hears that the views
    experiment runs its stand-in."""
    units = params["units"]
    if experiment == "classes":
        source = "animals + objects" if use_objects else "animals"
        return source, class_units(meta, images, units, params["images_per_class"], params["test_images"], rng)
    if use_objects:
        select = object_units if experiment == "objects" else view_units
        cls = params["object_class"]
        return f"objects ({cls})", select(meta, images, units, cls, params["test_images"], rng)
    cls = params["animal_class"]
    if experiment == "objects":
        source = f"animals ({cls}: each picture one object)"
        return source, object_units(meta, images, units, cls, params["test_images"], rng)
    if warn:
        warn(
            "views: object silhouettes are not used (chop_eval.use_objects / shapes.datasets); "
            f"running the stand-in: in-plane rotations of one {cls} silhouette"
        )
    return f"{STAND_IN_VIEWS}: {cls}", rotation_units(meta, images, units, cls, params["test_images"], rng)


def linear_baseline(units: Sequence[int], values: Sequence[float]) -> np.ndarray:
    """Section 3.4.1: the smallest unit's value scaled linearly, value(n0) * n / n0."""
    units = np.asarray(units, dtype=float)
    values = np.asarray(values, dtype=float)
    i0 = int(np.argmin(units))
    return values[i0] * units / units[i0]


def run(
    experiment: str,
    source: str,
    units: list[Unit],
    learn: Callable[[np.ndarray], tuple[pd.DataFrame, object]],
    infer_time: Callable[[object, np.ndarray], float],
    top_parts: int,
    log: Callable[[str], None] | None = None,
) -> pd.DataFrame:
    """Learn a vocabulary per unit and measure it; returns rows of GROWTH_SCHEMA with baselines filled.

    `learn(train_images)` returns (parts table with columns layer, value; and an opaque vocabulary);
    rows: one per (unit, layer) with the unit's MDL and timing repeated, layer 0 = the whole vocabulary.
    `infer_time(vocabulary, test_images)` returns seconds for the whole batch of test images.
    """
    rows = []
    for u in units:
        t0 = time.perf_counter()
        parts, vocab = learn(u.train)
        learn_s = time.perf_counter() - t0
        sizes = parts.groupby("layer").size()
        values = parts.loc[parts.layer > 1, "value"].dropna().sort_values()
        mdl = float(values.head(top_parts).mean()) if len(values) else np.nan
        ms = 1000.0 * infer_time(vocab, u.test) / max(len(u.test), 1)
        base = dict(
            experiment=experiment,
            source=source,
            unit=u.n,
            mdl_top=mdl,
            inference_ms=ms,
            n_train=len(u.train),
            n_test=len(u.test),
        )
        rows.append({**base, "layer": 0, "n_parts": float(sizes.sum())})
        rows += [{**base, "layer": int(layer), "n_parts": float(count)} for layer, count in sizes.items()]
        if log:
            log(
                f"{experiment} n={u.n}: parts/layer {sizes.to_dict()}, MDL(top {top_parts}) {mdl:.4f}, "
                f"{ms:.2f} ms/image, learned in {learn_s:.1f}s"
            )
    df = pd.DataFrame(rows)
    df["n_parts_baseline"] = np.nan
    for _, g in df.groupby("layer"):
        df.loc[g.index, "n_parts_baseline"] = linear_baseline(g.unit, g.n_parts)
    per_unit = df[df.layer == 0]
    for col, out in (("mdl_top", "mdl_top_baseline"), ("inference_ms", "inference_baseline_ms")):
        df[out] = df.unit.map(dict(zip(per_unit.unit, linear_baseline(per_unit.unit, per_unit[col]))))
    return df[GROWTH_SCHEMA.names]


def table_view(df: pd.DataFrame) -> pd.DataFrame:
    """The Markdown view of a `run` table: one row per unit with its training images, MDL of the top parts,
    inference time, parts per layer and in all, and the linear baseline of the total."""
    view = df.pivot_table(index="unit", columns="layer", values="n_parts")
    view.columns = ["parts (all)" if l == 0 else f"parts L{l}" for l in view.columns]
    per_unit = df[df.layer == 0].set_index("unit")
    view = (
        per_unit[["n_train", "mdl_top", "inference_ms"]]
        .join(view)
        .join(per_unit.n_parts_baseline.rename("linear (all)"))
    )
    return view.reset_index()


def plot(df: pd.DataFrame, title: str):
    """Figures 3.10-3.12: (a) parts per layer, (b) mean MDL of the top parts, (c) inference time; dashed = linear."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    for layer, g in df.groupby("layer"):
        name = "all layers" if layer == 0 else f"layer {layer}"
        (line,) = axes[0].plot(g.unit, g.n_parts, marker="o", label=name)
        axes[0].plot(g.unit, g.n_parts_baseline, ls="--", color=line.get_color(), alpha=0.6)
    axes[0].set(title="(a) vocabulary size (dashed: linear)", ylabel="parts", yscale="log")
    per_unit = df[df.layer == 0]
    panels = (
        (axes[1], "mdl_top", "mdl_top_baseline", "(b) mean MDL value of top parts"),
        (axes[2], "inference_ms", "inference_baseline_ms", "(c) inference time (ms/image)"),
    )
    for ax, col, base, label in panels:
        ax.plot(per_unit.unit, per_unit[col], marker="o", label="CHOP")
        ax.plot(per_unit.unit, per_unit[base], ls="--", label="linear baseline")
        ax.set(title=label)
        ax.legend(fontsize=8)
    axes[0].legend(fontsize=7, ncol=2)
    for ax in axes:
        ax.set_xlabel(f"number of {df.experiment.iloc[0]}" if len(df) else "units")
    fig.suptitle(title)
    fig.tight_layout()
    return fig
