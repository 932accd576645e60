"""The HTML report covers every figure and table under results/."""

import pandas as pd
import pyarrow as pa

from pipeline.core.io import write_parquet
from pipeline.core.report import build_report


def test_report_lists_figures_and_tables(tmp_path):
    res = tmp_path / "results"
    (res / "stage_a").mkdir(parents=True)
    (res / "stage_a" / "fig.png").write_bytes(b"\x89PNG fake")
    write_parquet(pd.DataFrame({"x": [1, 2, 3], "blob": [b"a", b"b", b"c"]}), res / "stage_a" / "t.parquet",
                  pa.schema([("x", pa.int64()), ("blob", pa.binary())]), seed=5)  # fmt: skip
    (res / "stage_b").mkdir()
    (res / "stage_b" / "table.md").write_text("| a |\n|---|\n| 1 |\n")
    out = build_report(res, res / "report" / "index.html", "t")
    page = out.read_text()
    assert "../stage_a/fig.png" in page and "stage_a/t.parquet" in page and "3 rows" in page and "seed 5" in page
    assert "blob" in page.split("schema")[1] and "<td>b'a'</td>" not in page, "binary columns are not dumped"
    assert "| a |" in page
