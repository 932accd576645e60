"""The HTML report covers every figure and table under results/."""

import pandas as pd
import pyarrow as pa
import pytest

from pipeline.core.formats import write_parquet
from pipeline.reporting import thesis_values as TV
from pipeline.reporting.report import build_report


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


def _thesis_tables():
    from pipeline.reporting.report import SECTIONS

    return sorted({v for s in SECTIONS for v in s.values if v.startswith("Table")})


def test_report_follows_the_thesis_and_says_what_is_absent(tmp_path):
    """Every thesis table the report promises is on the page, with its section; absent artifacts are said so."""
    import numpy as np

    from pipeline.grasping.evaluation import mcnemar as MC

    res = tmp_path / "results"
    (res / "chop").mkdir(parents=True)
    write_parquet(
        pd.DataFrame({"source": "objects", "or_grouping": [False, False, True, True], "top_k": [1, 5, 1, 5],
                      "accuracy": [0.20, 0.60, 0.25, 0.70]}),
        res / "chop" / "or_ablation.parquet",
    )  # fmt: skip
    (res / "chop" / "or_ablation.md").write_text("### OR ablation\n\n| a | b |\n|---|---|\n| 1 | 2 |\n")
    (res / "grasping" / "paired").mkdir(parents=True)
    t = np.array(TV.TABLE_5_5[("gea1", "gm")])
    gea1 = [True] * int(t[0].sum()) + [False] * int(t[1].sum())
    gm = [True] * int(t[0, 0]) + [False] * int(t[0, 1]) + [True] * int(t[1, 0]) + [False] * int(t[1, 1])
    write_parquet(MC.compare(pd.DataFrame({"gea1": gea1, "gm": gm}), [("gea1", "gm")], TV.TABLE_5_5_EFFECT,
                             thesis=TV.TABLE_5_5, thesis_p=TV.TABLE_5_5_P),
                  res / "grasping" / "paired" / "mcnemar.parquet")  # fmt: skip
    out = build_report(res, res / "report" / "index.html", "t", summary_md=res / "report" / "summary.md")
    page = out.read_text()
    for table in _thesis_tables():
        assert table in page, f"{table} missing from the report"
    assert {"Table 3.1", "Table 3.3", "Table 3.5", "Table 5.2", "Table 5.3", "Table 5.5"} <= set(_thesis_tables())
    for sid in ("3.4", "3.4.5", "3.5", "5.2", "5.5", "5.6"):
        assert f"id='s{sid}'" in page
    assert "Summary: what reproduced" in page and "Appendix" in page
    assert "not in this run" in page  # e.g. 3.5: no classification artifacts here
    summary = (res / "report" / "summary.md").read_text()
    # the synthetic trial is Table 5.5 itself: GEA1 vs GM reproduces, the OR gains too
    assert "| 5.6 | GEA1 beats GM, two-tailed McNemar (Table 5.5) |" in summary
    line = next(ln for ln in summary.splitlines() if "GEA1 beats GM" in ln)
    assert "| reproduced |" in line and "p = 0.0442" in line
    rate = next(ln for ln in summary.splitlines() if "GEA1 success in the paired trial" in ln)
    assert "| 77.6 % | 77.6 % (" in rate and "| reproduced |" in rate
    assert "OR grouping improves top-5" in summary and "absent" in summary


@pytest.mark.parametrize(
    ("n", "b", "c", "verdict"),
    [
        (120, 30, 8, "reproduced"),  # GEA1 wins the discordant pairs, significant, with power
        (120, 8, 30, "not reproduced"),  # significant, but the other way round
        (120, 15, 15, "not reproduced"),  # no difference
        (30, 5, 3, "inconclusive"),  # too few scenes to see the thesis's effect (power < 80 %)
    ],
)
def test_trial_verdicts(tmp_path, n, b, c, verdict):
    """The 5.6 McNemar verdict follows b, c, p and the power, from a trial table built like the trial's own."""
    from pipeline.grasping.evaluation import mcnemar as MC
    from pipeline.reporting.report import check_trial

    both = (n - b - c) // 2
    gea1 = [True] * both + [True] * b + [False] * c + [False] * (n - both - b - c)
    gm = [True] * both + [False] * b + [True] * c + [False] * (n - both - b - c)
    res = tmp_path / "results"
    (res / "grasping" / "paired").mkdir(parents=True)
    table = MC.compare(pd.DataFrame({"gea1": gea1, "gm": gm}), [("gea1", "gm")], TV.TABLE_5_5_EFFECT)
    write_parquet(table, res / "grasping" / "paired" / "mcnemar.parquet")
    (finding,) = [f for f in check_trial(res) if f.claim.startswith("GEA1 beats GM")]
    assert finding.verdict == verdict, finding
    assert f"b = {b}, c = {c}" in finding.ours


def test_gm_section_shows_the_failure_split_and_the_demo_check_beside_table_5_2(tmp_path):
    from pipeline.reporting.report import SECTIONS, section_html

    res = tmp_path / "results"
    for rel, title in (("grasping/failures/failures.md", "Where the grasps fail"),
                       ("grasping/demo_check/demo_check.md", "Demos under noise")):  # fmt: skip
        (res / rel).parent.mkdir(parents=True, exist_ok=True)
        (res / rel).write_text(f"### {title}\n\n| a | b |\n|---|---|\n| 1 | 2 |\n")
    (res / "grasping/failures/failures.png").write_bytes(b"png")
    gm = next(s for s in SECTIONS if s.sid == "5.2")
    page, _ = section_html(gm, res, res / "report" / "index.html")
    assert "Where the grasps fail" in page and "Demos under noise" in page and "failures/failures.png" in page
    assert "Table 5.2" in page
