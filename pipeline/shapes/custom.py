"""A user's own shape dataset (the `custom` kind of `pipeline.shapes.datasets`, config `shapes.custom`): a folder of
images and a CSV of (file, label, split), read into a `Shapes` with the same table as the built-in datasets.

Each check names every bad row it finds (the first `MAX_LISTED`, then how many more): splits other than train/test,
labels that are neither all integers nor all class names, missing, empty or unreadable files, classes with test
images but no training image. Images are converted to 8-bit grey (colour, alpha, 16-bit and float inputs) and
resized; every conversion is counted in `Shapes.notes` and logged.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pandas as pd

from pipeline.shapes.datasets import DataError, Shapes, metadata_rows

MAX_LISTED = 10  # bad rows named in one error message (the count says how many more)


def _labels(values: list[str], csv: Path) -> tuple[np.ndarray, list[str]]:
    """Labels as class indices and names: all integers (classes numbered by value) or all names (sorted).

    A label like `2.5`, an empty one, or a mix of integers and names is an error naming the rows."""
    errors = []
    kinds = []
    for i, v in enumerate(values):
        v = v.strip()
        if v == "":
            errors.append(f"row {i + 2}: empty label")
            kinds.append("")
            continue
        try:
            int(v)
            kinds.append("int")
            continue
        except ValueError:
            pass
        try:
            float(v)
            errors.append(f"row {i + 2}: label {v!r} is not an integer")
            kinds.append("")
        except ValueError:
            kinds.append("name")
    if not errors and "int" in kinds and "name" in kinds:
        minority = "int" if kinds.count("int") < kinds.count("name") else "name"
        errors = [f"row {i + 2}: label {values[i]!r} mixes integers and class names"
                  for i, k in enumerate(kinds) if k == minority]  # fmt: skip
    if errors:
        raise DataError(_listed(csv, "bad labels", errors))
    if kinds and kinds[0] == "int":
        ints = [int(v) for v in values]
        uniq = sorted(set(ints))
        return np.array([uniq.index(v) for v in ints]), [str(v) for v in uniq]
    names = sorted({v.strip() for v in values})
    return np.array([names.index(v.strip()) for v in values]), names


def _listed(csv: Path, what: str, errors: list[str]) -> str:
    more = f"\n  ... and {len(errors) - MAX_LISTED} more" if len(errors) > MAX_LISTED else ""
    return f"{csv}: {len(errors)} {what}:\n  " + "\n  ".join(errors[:MAX_LISTED]) + more


def _to_grey(img: np.ndarray, notes: dict[str, int]) -> np.ndarray:
    """Any image cv2 reads as 8-bit grey: colour averaged to luma, alpha used as the shape when the colour is
    flat, 16-bit and float scaled; each conversion counted in `notes`."""
    if img.ndim == 3 and img.shape[2] == 4:
        bgr, alpha = img[..., :3], img[..., 3]
        if np.ptp(alpha) > 0 and np.ptp(bgr) == 0:  # a cut-out on a transparent background: the alpha is the shape
            notes["alpha used as the shape"] = notes.get("alpha used as the shape", 0) + 1
            img = alpha
        else:
            img = cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY)
            notes["colour converted to grey"] = notes.get("colour converted to grey", 0) + 1
    elif img.ndim == 3:
        img = cv2.cvtColor(img[..., :3], cv2.COLOR_BGR2GRAY) if img.shape[2] >= 3 else img[..., 0]
        notes["colour converted to grey"] = notes.get("colour converted to grey", 0) + 1
    if img.dtype != np.uint8:
        hi = float(np.max(img)) if img.size else 0.0
        img = np.clip(img.astype(np.float64) * (255.0 / hi if hi > 0 else 0.0), 0, 255).astype(np.uint8)
        notes["scaled to 8 bits"] = notes.get("scaled to 8 bits", 0) + 1
    return img


def custom(folder: str | Path, csv: str | Path, size: int = 28, log=None) -> Shapes:
    """A user's own shapes: `csv` has columns file, label, split; `file` is relative to `folder`.

    Labels are all integers (classes numbered in order of value) or all class names (numbered in sorted order);
    anything else is an error naming the rows. Missing, empty and unreadable files are an error naming each row
    and file (all of them, not just the first). Conversions are counted in `Shapes.notes` and logged: colour to
    grey, alpha as the shape, 16-bit to 8, resized (non-square images are stretched). White-on-black is
    expected; images whose border is mostly white are counted as probably inverted (invert yours).
    """
    folder, csv = Path(folder), Path(csv)
    if not csv.exists():
        raise DataError(f"{csv}: CSV of the custom dataset is missing")
    rows = pd.read_csv(csv, dtype=str, keep_default_na=False)
    missing = {"file", "label", "split"} - set(rows.columns)
    if missing:
        raise DataError(f"{csv}: missing column(s) {sorted(missing)}; expected file, label, split")
    if rows.empty:
        raise DataError(f"{csv}: no rows")
    split = rows["split"].str.strip()
    bad = [f"row {i + 2}: split {v!r}" for i, v in enumerate(split) if v not in ("train", "test")]
    if bad:
        raise DataError(_listed(csv, "rows whose split is not train or test", bad))
    labels, names = _labels(rows["label"].tolist(), csv)
    images = np.empty((len(rows), size, size), np.uint8)
    notes: dict[str, int] = {}
    errors = []
    for i, rel in enumerate(rows["file"]):
        path = folder / rel.strip()
        where = f"row {i + 2} ({rel!r})"
        if not rel.strip():
            errors.append(f"{where}: no file named")
            continue
        if not path.is_file():
            errors.append(f"{where}: file not found: {path}")
            continue
        if path.stat().st_size == 0:
            errors.append(f"{where}: empty file: {path}")
            continue
        img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        if img is None or img.size == 0:
            errors.append(f"{where}: not an image OpenCV can read: {path}")
            continue
        img = _to_grey(img, notes)
        if img.shape != (size, size):
            key = "resized" if img.shape[0] == img.shape[1] else "non-square, stretched to square"
            notes[key] = notes.get(key, 0) + 1
            interp = cv2.INTER_AREA if min(img.shape) >= size else cv2.INTER_LINEAR
            img = cv2.resize(img, (size, size), interpolation=interp)
        border = np.concatenate([img[0], img[-1], img[:, 0], img[:, -1]])
        if border.mean() > 127:
            notes["mostly white border (black on white? invert it)"] = (
                notes.get("mostly white border (black on white? invert it)", 0) + 1
            )
        images[i] = img
    if errors:
        raise DataError(_listed(csv, "unusable image rows", errors))
    table = metadata_rows(split.to_numpy(), labels, names)
    trained = set(table.loc[table.split == "train", "class_name"])
    untrained = [f"class {c!r}: test images but no train image" for c in names if trained and c not in trained]
    if untrained:  # a class the classifier never sees in training cannot be scored fairly
        raise DataError(_listed(csv, "classes without training images", untrained))
    if log is not None:
        for what, n in sorted(notes.items()):
            log.info("custom shapes %s: %d of %d images %s", csv, n, len(rows), what)
    return Shapes(table, images, notes)
