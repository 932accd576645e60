"""Markdown views of result tables: every table is Parquet (the data) plus a `.md` beside it (for people).

The report collects both; the Markdown is rendered here rather than by `DataFrame.to_markdown` so that the
project does not depend on `tabulate` being installed.
"""

from __future__ import annotations

import os
from collections.abc import Sequence

import numpy as np
import pandas as pd

from pipeline.core.atomic import atomic_path


def _cell(value, digits: int) -> str:
    if isinstance(value, (float, np.floating)):
        return "" if np.isnan(value) else f"{value:.{digits}f}"
    return str(value).replace("|", "\\|").replace("\n", " ")


def to_markdown(df: pd.DataFrame, title: str | None = None, digits: int = 4, notes: Sequence[str] = ()) -> str:
    """A GitHub-flavoured Markdown table (numbers right-aligned), with an optional heading and notes below."""
    cols = [str(c) for c in df.columns]
    numeric = [pd.api.types.is_numeric_dtype(df[c]) for c in df.columns]
    lines = [f"### {title}", ""] if title else []
    lines.append("| " + " | ".join(cols) + " |")
    lines.append("|" + "|".join("---:" if n else ":---" for n in numeric) + "|")
    for row in df.itertuples(index=False):
        lines.append("| " + " | ".join(_cell(v, digits) for v in row) + " |")
    if notes:
        lines += [""] + [f"{n}" for n in notes]
    return "\n".join(lines) + "\n"


def write_markdown(text: str | Sequence[str], path: str | os.PathLike) -> None:
    """Write one or more Markdown blocks atomically (blank line between blocks)."""
    blocks = [text] if isinstance(text, str) else list(text)
    with atomic_path(path, suffix=".md") as tmp:
        tmp.write_text("\n".join(blocks))
