"""One checked claim of the report (`pipeline.reporting.report`) and the optional-table read its checks share."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from pipeline.core.formats import read_parquet


@dataclass
class Finding:
    section: str
    claim: str
    thesis: str
    ours: str
    verdict: str  # reproduced | ABOVE | not reproduced | inconclusive (underpowered) | different data | absent
    note: str = ""


def read_optional(results: Path, rel: str) -> pd.DataFrame | None:
    """The Parquet table `rel` under `results`, or None where this run did not build it."""
    p = Path(results) / rel
    return read_parquet(p) if p.exists() else None
