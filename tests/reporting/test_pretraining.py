"""Section 6.3 in the report: the hybrid's table and figure, and the check of the hypothesis that a CNN started
from CHOP's parts converges faster (pipeline.reporting.pretraining)."""

import pandas as pd

from pipeline.core.formats import write_parquet
from pipeline.reporting.pretraining import check_hybrid
from pipeline.reporting.report import SECTIONS, section_html


def summary(chop_epochs: float, chop_reached: int) -> pd.DataFrame:
    return pd.DataFrame({"dataset": ["mnist_rot"] * 2, "init": ["chop", "random"], "seeds": 3, "target": 0.6,
                         "reached": [chop_reached, 3], "epochs_to_target_mean": [chop_epochs, 6.0],
                         "epochs_to_target_std": 1.0, "test_accuracy_mean": [0.77, 0.73], "test_accuracy_std": 0.01,
                         "best_val_accuracy_mean": 0.75})  # fmt: skip


def test_section_shows_the_hybrid_and_checks_the_convergence_hypothesis(tmp_path):
    res = tmp_path / "results"
    (res / "chop" / "hybrid").mkdir(parents=True)
    assert check_hybrid(res)[0].verdict == "absent"
    write_parquet(summary(3.0, 3), res / "chop" / "hybrid" / "summary.parquet")
    (res / "chop" / "hybrid" / "hybrid.md").write_text("| dataset | start |\n|:---|:---|\n| mnist_rot | chop |\n")
    (res / "chop" / "hybrid" / "curves.png").write_bytes(b"png")
    section = next(s for s in SECTIONS if s.sid == "6.3")
    page, findings = section_html(section, res, tmp_path / "report" / "index.html")
    assert [f.verdict for f in findings] == ["reproduced"] and "3.0 vs 6.0 epochs" in findings[0].ours
    assert "curves.png" in page and "<td>mnist_rot</td>" in page
    # slower, or never reached by the CHOP start: not reproduced
    for epochs, reached in ((8.0, 3), (3.0, 0)):
        write_parquet(summary(epochs, reached), res / "chop" / "hybrid" / "summary.parquet")
        assert check_hybrid(res)[0].verdict == "not reproduced"
    # neither start reached the target: nothing decided
    write_parquet(summary(3.0, 0).assign(reached=0), res / "chop" / "hybrid" / "summary.parquet")
    assert check_hybrid(res)[0].verdict == "inconclusive"
    # the CHOP start faster on the one seed that reached it, the other two never: the means do not compare
    write_parquet(summary(2.0, 1), res / "chop" / "hybrid" / "summary.parquet")
    assert check_hybrid(res)[0].verdict == "inconclusive"
