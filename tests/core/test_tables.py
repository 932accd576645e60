import numpy as np
import pandas as pd

from pipeline.core.tables import to_markdown, write_markdown


def test_markdown_table(tmp_path):
    df = pd.DataFrame({"method": ["a|b", "c"], "acc": [0.5, np.nan], "n": [1, 2]})
    md = to_markdown(df, "T", digits=2, notes=["note"])
    lines = md.splitlines()
    assert lines[0] == "### T"
    assert lines[2] == "| method | acc | n |"
    assert lines[3] == "|:---|---:|---:|"
    assert lines[4] == "| a\\|b | 0.50 | 1 |"
    assert lines[5] == "| c |  | 2 |"
    assert lines[-1] == "note"
    write_markdown([md, md], tmp_path / "x.md")
    assert (tmp_path / "x.md").read_text().count("### T") == 2
