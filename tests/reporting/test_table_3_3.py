"""Table 3.3 (Section 3.5.1) in the report: the thesis's five published rows beside this run's methods."""

import pandas as pd

from pipeline.core.tables import to_markdown
from pipeline.reporting import table_3_3 as T33
from pipeline.reporting.report import SECTIONS, section_html


def summary() -> pd.DataFrame:
    """A constructed classification summary: M-R and M-RBI at the thesis's sizes, CS absent, and animals (not in
    Table 3.3)."""
    rows = [("mnist_rot", "chop", 0.8398), ("mnist_rot", "hog_svm", 0.8078), ("mnist_rot", "cnn", 0.8801),
            ("mnist_rot", "pixels_knn", 0.8433), ("mnist_rbi", "chop", 0.653), ("mnist_rbi", "cnn", 0.812),
            ("animals", "chop", 0.787)]  # fmt: skip
    return pd.DataFrame([dict(dataset=d, method=m, accuracy_mean=a, accuracy_std=0.0, repeats=1,
                              n_train=12000 if d != "animals" else 500, n_test=50000 if d != "animals" else 500)
                         for d, m, a in rows])  # fmt: skip


def test_table_3_3_has_the_published_rows_then_the_measured_ones():
    t = T33.table_3_3(summary()).set_index("algorithm")
    assert list(t.columns) == ["CS", "M-R", "M-RBI", "source"]
    published = t[t.source == "thesis"]
    assert list(published.index)[:4] == ["DBN-3 [112]", "DAE-2 [27]", "CAE-2 [27]", "mDAE-2 [27]"]
    assert published.loc["mDAE-2 [27]"].tolist()[:3] == ["81.90", "89.64", "53.88"]
    assert published.loc["CHOP (thesis, with [158])"].tolist()[:3] == ["84.15", "90.16", "77.15"]
    assert published.loc["DAE-2 [27]", "M-RBI"] == "55.08" and published.loc["CAE-2 [27]", "CS"] == "80.70"
    ours = t[t.source == "this run"]
    assert ours.loc["CHOP, pyramid descriptor"].tolist()[:3] == ["-", "83.98", "65.30"]
    assert ours.loc["HOG + linear SVM", "M-RBI"] == "-" and ours.loc["small CNN (early stopping)", "M-RBI"] == "81.20"
    assert ours.loc["split (train / test images)"].tolist()[:3] == ["-", "12000 / 50000", "12000 / 50000"]
    assert "animals" not in " ".join(t.index) and "78.70" not in t.to_string()


def test_report_section_shows_table_3_3_beside_the_published_rows(tmp_path):
    res = tmp_path / "results"
    (res / "chop").mkdir(parents=True)
    (res / "chop" / "table_3_3.md").write_text(to_markdown(T33.table_3_3(summary()), "Table 3.3 layout"))
    section = next(s for s in SECTIONS if s.sid == "3.5")
    page, _ = section_html(section, res, res / "report" / "index.html")
    mine = page.split("This run")[1]
    assert "chop/table_3_3.md" in mine and "mDAE-2 [27]" in mine and "89.64" in mine and "83.98" in mine
    assert mine.index("CHOP (thesis, with [158])") < mine.index("CHOP, pyramid descriptor")
