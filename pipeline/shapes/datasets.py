"""Shape datasets for Part I (thesis Sections 3.4-3.5): real data, seeded derivations, user folders.

Every dataset becomes one table (`results/shapes/{dataset}/images.parquet`, schema `IMAGES_SCHEMA`):
id, split ("train"/"test"), label, class_name, height, width, image (raw uint8 bytes, row-major;
0 = background, 255 = shape). Kinds:

- `animals`: real clip-art animal silhouettes (10 classes), the Animals protocol of Section 3.5.3
  (a fixed number per class for training, the rest for testing). Exact duplicates are dropped first so the
  same picture cannot sit in both splits.
- `mnist`: the canonical MNIST split, seeded subsample.
- `mnist_rot`: MNIST-Rotation of Section 3.5.1: digits rotated uniformly in [0, 2 pi); train and test are drawn
  without replacement from the pooled 70,000 digits, as the original benchmark pooled them.
- `mnist_rbi`: MNIST-RBI of Section 3.5.1: a rotated digit over a random patch of a real grey photograph
  (the photographs that ship inside scikit-image).
- `convex`: the Convex Shapes (CS) set of Section 3.5.1: one white region that is convex or not.
- custom: a folder of images plus a CSV of (file, label, split), read and checked by `pipeline.shapes.custom`.

`combine_shapes` puts datasets together (the animals, then the object silhouettes) for the growth experiments.
"""

from __future__ import annotations

import gzip
import hashlib
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
import pyarrow as pa

from pipeline.core.formats import read_table

IMAGES_SCHEMA = pa.schema(
    [
        ("id", pa.int64()),
        ("split", pa.string()),
        ("label", pa.int32()),
        ("class_name", pa.string()),
        ("height", pa.int32()),
        ("width", pa.int32()),
        ("image", pa.binary()),
    ]
)

MNIST_FILES = {
    "train_images": "mnist/train-images.idx3-ubyte.gz",
    "train_labels": "mnist/train-labels.idx1-ubyte.gz",
    "test_images": "mnist/t10k-images.idx3-ubyte.gz",
    "test_labels": "mnist/t10k-labels.idx1-ubyte.gz",
}
ANIMALS_FILE = "animal-silhouettes/animal_silhouettes.npz"
#: resource files each built-in dataset reads (relative to the resources folder)
DATASET_FILES = {
    "animals": [ANIMALS_FILE],
    "mnist": list(MNIST_FILES.values()),
    "mnist_rot": list(MNIST_FILES.values()),
    "mnist_rbi": list(MNIST_FILES.values()),
    "convex": [],
}
DIGITS = [str(d) for d in range(10)]
#: real grey photographs shipped inside scikit-image (used as MNIST-RBI backgrounds)
BACKGROUND_PHOTOS = [
    "camera.png", "astronaut.png", "coffee.png", "chelsea.png", "coins.png", "moon.png", "rocket.jpg", "brick.png",
    "grass.png", "gravel.png", "motorcycle_left.png", "hubble_deep_field.jpg",
]  # fmt: skip


class DataError(RuntimeError):
    """Input data missing or corrupt; the message names the file."""


@dataclass
class Shapes:
    """A dataset in memory: metadata rows and the images they describe (N x H x W uint8)."""

    table: pd.DataFrame  # id, split, label, class_name (+ extra columns)
    images: np.ndarray
    notes: dict[str, int] = field(default_factory=dict)  # counted input conversions (custom datasets)


# ----------------------------------------------------------------------------------------------
# Vendored resources
# ----------------------------------------------------------------------------------------------
def verify_checksums(resources: str | Path, files: list[str]) -> None:
    """Check `files` against `resources/SHA256SUMS`; raise DataError naming a missing or corrupt file."""
    resources = Path(resources)
    sums_file = resources / "SHA256SUMS"
    if not sums_file.exists():
        raise DataError(f"checksum list missing: {sums_file}")
    expected = {}
    for line in sums_file.read_text().splitlines():
        if line.strip():
            digest, name = line.split(maxsplit=1)
            expected[name.strip().lstrip("*")] = digest
    for name in files:
        path = resources / name
        if name not in expected:
            raise DataError(f"{path}: no checksum in {sums_file}")
        if not path.exists():
            raise DataError(f"{path}: file missing (vendored data; restore it from the repository)")
        digest = hashlib.sha256(path.read_bytes()).hexdigest()
        if digest != expected[name]:
            raise DataError(f"{path}: checksum mismatch (sha256 {digest[:12]}..., expected {expected[name][:12]}...)")


def read_idx(path: str | Path) -> np.ndarray:
    """Read a gzipped IDX file (MNIST's format) into a uint8 array."""
    with gzip.open(path, "rb") as fh:
        data = fh.read()
    magic = int.from_bytes(data[:4], "big")
    if magic >> 8 != 0x08:  # 0x08: unsigned byte
        raise DataError(f"{path}: not a uint8 IDX file (magic {magic:#x})")
    ndim = magic & 0xFF
    shape = [int.from_bytes(data[4 + 4 * i : 8 + 4 * i], "big") for i in range(ndim)]
    return np.frombuffer(data, np.uint8, offset=4 + 4 * ndim).reshape(shape)


def load_mnist(resources: str | Path) -> dict[str, np.ndarray]:
    resources = Path(resources)
    return {key: read_idx(resources / rel) for key, rel in MNIST_FILES.items()}


# ----------------------------------------------------------------------------------------------
# Built-in datasets
# ----------------------------------------------------------------------------------------------
def _resize(images: np.ndarray, size: int) -> np.ndarray:
    if images.shape[1:] == (size, size):
        return images
    interp = cv2.INTER_AREA if size < images.shape[1] else cv2.INTER_LINEAR
    return np.stack([cv2.resize(im, (size, size), interpolation=interp) for im in images])


def metadata_rows(split: np.ndarray, labels: np.ndarray, names: list[str]) -> pd.DataFrame:
    """A dataset's metadata table: id (0, 1, ...), split, label and its class name (`names[label]`)."""
    return pd.DataFrame(
        {
            "id": np.arange(len(split), dtype=np.int64),
            "split": split,
            "label": labels.astype(np.int32),
            "class_name": [names[i] for i in labels],
        }
    )


def animals(resources: str | Path, n_train: int, n_test: int, rng: np.random.Generator, size: int = 28) -> Shapes:
    """Animal silhouettes, Section 3.5.3 protocol: n_train/classes per class for training, then test."""
    with np.load(Path(resources) / ANIMALS_FILE, allow_pickle=False) as npz:
        images, labels, names = npz["images"], npz["labels"], [str(n) for n in npz["class_names"]]
    masks = np.where(images >= 128, 255, 0).astype(np.uint8)
    _, first = np.unique(masks.reshape(len(masks), -1), axis=0, return_index=True)
    keep = np.sort(first)  # exact duplicates out, original order kept
    masks, labels = masks[keep], labels[keep]
    n_cls = len(names)
    picks, splits = [], []
    for c in range(n_cls):
        idx = rng.permutation(np.flatnonzero(labels == c))
        tr, te = n_train // n_cls, n_test // n_cls
        picks += [idx[:tr], idx[tr : tr + te]]
        splits += [np.full(len(idx[:tr]), "train"), np.full(len(idx[tr : tr + te]), "test")]
    order = np.concatenate(picks)
    return Shapes(metadata_rows(np.concatenate(splits), labels[order], names), _resize(masks[order], size))


def mnist(resources: str | Path, n_train: int, n_test: int, rng: np.random.Generator, size: int = 28) -> Shapes:
    """Canonical MNIST split, seeded subsample of each."""
    m = load_mnist(resources)
    tr = rng.choice(len(m["train_images"]), min(n_train, len(m["train_images"])), replace=False)
    te = rng.choice(len(m["test_images"]), min(n_test, len(m["test_images"])), replace=False)
    images = np.concatenate([m["train_images"][tr], m["test_images"][te]])
    labels = np.concatenate([m["train_labels"][tr], m["test_labels"][te]])
    split = np.array(["train"] * len(tr) + ["test"] * len(te))
    return Shapes(metadata_rows(split, labels, DIGITS), _resize(images, size))


def rotate(images: np.ndarray, angles: np.ndarray, interpolation: int = cv2.INTER_LINEAR) -> np.ndarray:
    """Rotate each image about its centre by `angles` (radians, counter-clockwise), bilinear by default."""
    h, w = images.shape[1:]
    out = np.empty_like(images)
    for i, (im, a) in enumerate(zip(images, angles)):
        mat = cv2.getRotationMatrix2D(((w - 1) / 2, (h - 1) / 2), np.degrees(a), 1.0)
        out[i] = cv2.warpAffine(im, mat, (w, h), flags=interpolation, borderValue=0)
    return out


def _pooled_mnist(resources, n_train, n_test, rng) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    m = load_mnist(resources)
    pool = np.concatenate([m["train_images"], m["test_images"]])
    labels = np.concatenate([m["train_labels"], m["test_labels"]])
    if n_train + n_test > len(pool):
        raise DataError(f"asked for {n_train + n_test} digits, MNIST has {len(pool)}")
    order = rng.permutation(len(pool))[: n_train + n_test]
    split = np.array(["train"] * n_train + ["test"] * n_test)
    return pool[order], labels[order], split


def mnist_rot(resources, n_train: int, n_test: int, rng: np.random.Generator, size: int = 28) -> Shapes:
    """MNIST-Rotation (Section 3.5.1): uniform rotations in [0, 2 pi)."""
    images, labels, split = _pooled_mnist(resources, n_train, n_test, rng)
    rotated = rotate(images, rng.uniform(0.0, 2 * np.pi, len(images)))
    table = metadata_rows(split, labels, DIGITS)
    return Shapes(table, _resize(rotated, size))


def background_photos() -> list[np.ndarray]:
    """The real photographs that scikit-image ships, as grey uint8 (no download)."""
    import skimage.data

    photos = []
    for name in BACKGROUND_PHOTOS:
        path = Path(skimage.data.data_dir) / name
        img = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
        if img is None:
            raise DataError(f"{path}: background photograph missing from scikit-image")
        photos.append(img)
    return photos


def mnist_rbi(resources, n_train: int, n_test: int, rng: np.random.Generator, size: int = 28) -> Shapes:
    """MNIST-RBI (Section 3.5.1): a rotated digit over a random patch of a real grey photograph.

    The digit's ink is an alpha matte over the patch, so strokes stay white and the background is textured.
    """
    return mnist_rbi_with_mattes(resources, n_train, n_test, rng, size)[0]


def mnist_rbi_with_mattes(
    resources, n_train: int, n_test: int, rng: np.random.Generator, size: int = 28
) -> tuple[Shapes, np.ndarray]:
    """`mnist_rbi` and each image's digit matte (float32 (N, size, size) in [0, 1]: the foreground), drawn with the
    same random numbers, so the same seed gives the stage's images and their digit masks."""
    images, labels, split = _pooled_mnist(resources, n_train, n_test, rng)
    rotated = rotate(images, rng.uniform(0.0, 2 * np.pi, len(images))).astype(np.float32) / 255.0
    photos = background_photos()
    h, w = rotated.shape[1:]
    which = rng.integers(len(photos), size=len(images))
    out = np.empty(rotated.shape, np.uint8)
    for i, (digit, p) in enumerate(zip(rotated, which)):
        photo = photos[p]
        y, x = rng.integers(photo.shape[0] - h), rng.integers(photo.shape[1] - w)
        patch = photo[y : y + h, x : x + w].astype(np.float32)
        out[i] = np.clip(digit * 255.0 + (1.0 - digit) * patch, 0, 255).astype(np.uint8)
    table = metadata_rows(split, labels, DIGITS)
    table["background"] = [BACKGROUND_PHOTOS[p] for p in which]
    matte = _resize(np.round(rotated * 255.0).astype(np.uint8), size).astype(np.float32) / 255.0
    return Shapes(table, _resize(out, size)), matte


def solidity(mask: np.ndarray) -> float:
    """Area of the mask's shape over the area of its rasterised convex hull (0 for an empty mask)."""
    pts = cv2.findNonZero(mask)
    if pts is None:
        return 0.0
    hull = cv2.convexHull(pts)
    hull_mask = np.zeros_like(mask)
    cv2.fillConvexPoly(hull_mask, hull, 255)
    return float((mask > 0).sum()) / max(float((hull_mask > 0).sum()), 1.0)


def _random_convex(rng: np.random.Generator, size: int, scale: float) -> np.ndarray:
    pts = rng.uniform(-1, 1, (rng.integers(3, 9), 2)) * scale * size / 2 + rng.uniform(0.35, 0.65, 2) * size
    return cv2.convexHull(np.round(pts * 16).astype(np.int32))  # 4 fractional bits: smooth edges


def convex_shapes(n_train: int, n_test: int, rng: np.random.Generator, size: int = 28) -> Shapes:
    """Convex Shapes (Section 3.5.1): label 1 a single convex region, label 0 a clearly non-convex one.

    Convex: the hull of 3-8 random points. Non-convex: a union of 2-4 random convex polygons whose
    rasterised solidity (area over hull area) is below 0.8; convex ones must have solidity above 0.95
    after rasterisation. Both are one connected region covering at least 6% of the image.
    """
    n = n_train + n_test
    labels = rng.integers(0, 2, n)
    images = np.zeros((n, size, size), np.uint8)
    min_area = 0.06 * size * size
    for i, lab in enumerate(labels):
        while True:
            mask = np.zeros((size, size), np.uint8)
            parts = 1 if lab == 1 else int(rng.integers(2, 5))
            for _ in range(parts):
                cv2.fillConvexPoly(mask, _random_convex(rng, size, 0.9 if lab else 0.55), 255, cv2.LINE_8, 4)
            area = (mask > 0).sum()
            if area < min_area or cv2.connectedComponents(mask, connectivity=8)[0] != 2:
                continue  # one region per image, as in the CS set
            sol = solidity(mask)
            if (lab == 1 and sol > 0.95) or (lab == 0 and sol < 0.8):
                images[i] = mask
                break
    split = np.array(["train"] * n_train + ["test"] * n_test)
    return Shapes(metadata_rows(split, labels, ["non_convex", "convex"]), images)


def build(kind: str, resources: str | Path, n_train: int, n_test: int, rng: np.random.Generator, size: int) -> Shapes:
    """One built-in dataset by name."""
    if kind == "convex":
        return convex_shapes(n_train, n_test, rng, size)
    makers = {"animals": animals, "mnist": mnist, "mnist_rot": mnist_rot, "mnist_rbi": mnist_rbi}
    if kind not in makers:
        raise ValueError(f"unknown built-in shape dataset {kind!r}; known: {sorted([*makers, 'convex'])}")
    return makers[kind](resources, n_train, n_test, rng, size)


# ----------------------------------------------------------------------------------------------
# Tables
# ----------------------------------------------------------------------------------------------
def to_table(shapes: Shapes) -> pa.Table:
    """The images table: IMAGES_SCHEMA columns first, then any extra columns of `shapes.table`."""
    t = shapes.table.reset_index(drop=True)
    n, h, w = shapes.images.shape
    if len(t) != n:
        raise ValueError(f"{len(t)} rows but {n} images")
    cols = {
        "id": t["id"].to_numpy(np.int64),
        "split": t["split"].astype(str).to_numpy(),
        "label": t["label"].to_numpy(np.int32),
        "class_name": t["class_name"].astype(str).to_numpy(),
        "height": np.full(n, h, np.int32),
        "width": np.full(n, w, np.int32),
        "image": [im.tobytes() for im in np.ascontiguousarray(shapes.images, dtype=np.uint8)],
    }
    table = pa.Table.from_pydict(cols, schema=IMAGES_SCHEMA)
    for name in t.columns:
        if name not in cols:
            table = table.append_column(name, pa.array(t[name].to_numpy()))
    return table


def load_images(path: str | Path, split: str | None = None) -> tuple[pd.DataFrame, np.ndarray]:
    """Read an images table: (rows without the image column, uint8 array N x H x W)."""
    table = read_table(path)  # checksums verified (pipeline.core.formats)
    if split is not None:
        table = table.filter(pa.compute.equal(table["split"], split))
    if table.num_rows == 0:
        h = w = 0
        images = np.zeros((0, 0, 0), np.uint8)
    else:
        h, w = int(table["height"][0].as_py()), int(table["width"][0].as_py())
        images = np.frombuffer(b"".join(table["image"].to_pylist()), np.uint8).reshape(-1, h, w)
    return table.drop_columns(["image"]).to_pandas(), images


def combine_shapes(tables: Sequence[tuple[pd.DataFrame, np.ndarray]]) -> tuple[pd.DataFrame, np.ndarray]:
    """Concatenate shape datasets (e.g. animals, then object silhouettes) into one, resized to the first's size.

    `tables`: (rows, images) pairs as `load_images` returns them. Labels are renumbered by class name in order
    of appearance; extra columns (object_id, ...) are kept. The growth experiments of Sections 3.4.1-3.4.3 use it.
    """
    metas, imgs = [], []
    size = tables[0][1].shape[1:]
    for meta, images in tables:
        if images.shape[1:] != size:
            images = np.stack([cv2.resize(i, size[::-1], interpolation=cv2.INTER_AREA) for i in images])
        metas.append(meta)
        imgs.append(images)
    meta = pd.concat(metas, ignore_index=True)
    order = {c: i for i, c in enumerate(dict.fromkeys(meta.class_name))}
    meta["label"] = meta.class_name.map(order).astype(np.int32)
    return meta, np.concatenate(imgs)


def contact_sheet(shapes: Shapes, n: int, title: str):
    """A grid of the first `n` images of each split (interleaved by class), labelled; returns a figure."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = shapes.table.reset_index(drop=True)
    # round-robin over classes so every class shows up
    order = (
        t.assign(rank=t.groupby("label").cumcount()).sort_values(
            ["split", "rank", "label"], ascending=[False, True, True]
        )
    ).index.to_numpy()[:n]
    cols = int(np.ceil(np.sqrt(len(order)))) or 1
    rows = int(np.ceil(len(order) / cols)) or 1
    h, w = shapes.images.shape[1:] if len(shapes.images) else (1, 1)
    grid = np.full((rows * (h + 2), cols * (w + 2)), 128, np.uint8)
    fig, ax = plt.subplots(figsize=(cols * 0.9, rows * 0.9 + 0.6))
    for k, i in enumerate(order):
        r, c = divmod(k, cols)
        grid[r * (h + 2) + 1 : r * (h + 2) + 1 + h, c * (w + 2) + 1 : c * (w + 2) + 1 + w] = shapes.images[i]
        ax.text(
            c * (w + 2) + 2,
            r * (h + 2) + 5,
            t.loc[i, "class_name"][:8],
            color="yellow",
            fontsize=5,
            bbox={"facecolor": "black", "alpha": 0.5, "pad": 0.5, "linewidth": 0},
        )
    ax.imshow(grid, cmap="gray", vmin=0, vmax=255, interpolation="nearest")
    ax.set_axis_off()
    counts = t.groupby("split").size().to_dict()
    ax.set_title(f"{title}: {counts.get('train', 0)} train, {counts.get('test', 0)} test, "
                 f"{t['label'].nunique()} classes", fontsize=8)  # fmt: skip
    return fig
