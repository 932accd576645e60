"""The report (docs/architecture.md section 2.3): one HTML page that follows the thesis, section by section, with
every regenerated table beside the thesis's published numbers (`pipeline.reporting.thesis_values`) and every figure
captioned with its thesis counterpart; a generated summary at the top (what reproduced, what did not, by how much);
and, as an appendix, the browseable dump of every artifact of the run.

Sections (`SECTIONS`): 3.4 growth and OR ablation, 3.4.5 retrieval, 3.5 classification, 5.2 GM per class (the Table
5.2 counterpart, printed in 5.5; its failure split; the demonstrations under pose noise), 5.3-5.4 simulated data
(figures), 5.5 simulated evaluation, 5.6 paired trial, 6.3 the CNN initialised from CHOP's parts
(`pipeline.reporting.pretraining`), and the run's cost, "Where the time goes"
(`pipeline.reporting.profile`, the stage_profile rule's table and figure). A section whose artifacts are absent says
so instead of failing. Each check (`Finding`) compares one claim: a rate within `TOLERANCE_PTS` percentage points of
the thesis's (or a direction, "A above B", where the claim is one) is `reproduced`; a claim whose data differ from the
thesis's by design (other datasets) is `different data`, the numbers side by side.

Figures are linked, not copied (they sit beside the report under `results/`); in the appendix each Parquet table is
its schema, provenance metadata and first rows, or its Markdown (`*.md` beside the Parquet) where a stage wrote one.
"""

from __future__ import annotations

import html
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import pandas as pd
import pyarrow.parquet as pq

from pipeline.core.atomic import atomic_path
from pipeline.core.formats import read_metadata, read_parquet
from pipeline.grasping.evaluation import simulated as SE
from pipeline.reporting import thesis_values as TV
from pipeline.reporting.finding import Finding, read_optional
from pipeline.reporting.pretraining import check_hybrid

STYLE = """
body{font-family:system-ui,sans-serif;max-width:1200px;margin:2em auto;padding:0 1em;color:#222}
h2{border-bottom:2px solid #ccc;margin-top:2em} h3{margin-bottom:.2em}
table{border-collapse:collapse;font-size:12px;margin:.5em 0} td,th{border:1px solid #ddd;padding:2px 6px}
th{background:#f3f3f3} .meta{color:#666;font-size:12px} img{max-width:100%;border:1px solid #eee}
.figs{display:flex;flex-wrap:wrap;gap:12px} .figs figure{margin:0;max-width:560px}
figcaption{font-size:12px;color:#555} nav a{margin-right:1em} .absent{color:#a60;font-style:italic}
.reproduced{background:#e7f6e7} .not{background:#fbe9e7} .other{background:#f3f3f3}
.side{display:flex;gap:24px;flex-wrap:wrap} .side>div{flex:1;min-width:320px}
"""
TOLERANCE_PTS = 5.0  # a rate within 5 percentage points of the thesis's counts as reproduced


@dataclass
class Section:
    sid: str
    title: str
    thesis: str  # the thesis tables/figures this section regenerates
    tables: Sequence[tuple[str, str]] = ()  # (glob under results, caption)
    figures: Sequence[tuple[str, str]] = ()
    values: Sequence[str] = ()  # thesis tables (TV.table()["table"] values) of this section, shown beside
    check: Callable[[Path], list[Finding]] | None = None


def _pct(x: float) -> str:
    return "-" if x is None or pd.isna(x) else f"{100 * x:.1f} %"


ABOVE = "reproduced (above the thesis)"


def _rate_finding(
    sec: str, claim: str, thesis_pct: float, ours: float | None, note: str = "", above_ok: bool = False
) -> Finding:
    """Within `TOLERANCE_PTS` of the thesis: reproduced. With `above_ok` (a claim that is a level to reach, such as
    an accuracy) a rate above the thesis by more is `ABOVE`, not a failure to reproduce; below it by more, or
    off in either direction without `above_ok`, is "not reproduced"."""
    if ours is None or pd.isna(ours):
        return Finding(sec, claim, f"{thesis_pct:.1f} %", "-", "absent", note)
    diff = 100 * ours - thesis_pct
    if abs(diff) <= TOLERANCE_PTS:
        verdict = "reproduced"
    else:
        verdict = ABOVE if above_ok and diff > 0 else "not reproduced"
    return Finding(sec, claim, f"{thesis_pct:.1f} %", f"{100 * ours:.1f} % ({diff:+.1f} pts)", verdict, note)


# ----------------------------------------------------------------------------------------------
# Checks, one per section
# ----------------------------------------------------------------------------------------------
def check_growth(results: Path) -> list[Finding]:
    out = []
    for exp, fig in (("classes", "3.10"), ("objects", "3.11"), ("views", "3.12")):
        t = read_optional(results, f"chop/growth/{exp}.parquet")
        claim = f"vocabulary grows sub-linearly with the number of {exp} (Figure {fig}.a)"
        if t is None:
            out.append(Finding("3.4", claim, "sub-linear", "-", "absent"))
            continue
        tot = t[t["layer"] == 0].sort_values("unit")
        last = tot.iloc[-1]
        ratio = float(last["n_parts"]) / float(last["n_parts_baseline"]) if last["n_parts_baseline"] else float("nan")
        out.append(Finding("3.4", claim, "sub-linear (below the linear baseline)",
                           f"{int(last['n_parts'])} parts at {int(last['unit'])} {exp} vs linear "
                           f"{int(last['n_parts_baseline'])} ({ratio:.2f} x)",
                           "reproduced" if ratio < 1 else "not reproduced"))  # fmt: skip
    t = read_optional(results, "chop/or_ablation.parquet")
    for k, key in ((1, "top1"), (5, "top5")):
        before, after = TV.value(f"or_{key}_without"), TV.value(f"or_{key}_with")
        claim = f"OR grouping improves top-{k} object classification (3.4.4)"
        if t is None:
            out.append(Finding("3.4.4", claim, f"{before:.1f} -> {after:.1f} %", "-", "absent"))
            continue
        sub = t[t["top_k"] == k].set_index("or_grouping")["accuracy"]
        b, a = 100 * float(sub.get(False, float("nan"))), 100 * float(sub.get(True, float("nan")))
        out.append(Finding("3.4.4", claim, f"{before:.1f} -> {after:.1f} % ({after - before:+.1f} pts)",
                           f"{b:.1f} -> {a:.1f} % ({a - b:+.1f} pts)",
                           "reproduced" if a - b > 1.0 else "not reproduced",
                           "the direction (a gain of more than 1 pt) is the claim; levels depend on the generated "
                           "object set"))  # fmt: skip
    return out


def check_retrieval(results: Path) -> list[Finding]:
    out = []
    tabs = sorted(results.glob("chop/*/retrieval.parquet"))
    if not tabs:
        return [Finding("3.4.5", "bullseye retrieval (Table 3.2)", "87.9 / 93.3 %", "-", "absent")]
    for p in tabs:
        t = read_parquet(p)
        best = t.loc[t["bullseye"].idxmax()]
        out.append(Finding("3.4.5", f"bullseye retrieval on {best['dataset']} (Table 3.2)",
                           f"{TV.value('bullseye_tools35'):.1f} % (Tools-35), {TV.value('bullseye_myth'):.1f} % (Myth)",
                           f"{float(best['bullseye']):.1f} % (layers {best['layers']})", "different data",
                           "Tools-35 and Myth are not vendored; the animals silhouettes stand in"))  # fmt: skip
    return out


CLASSIFY = {d: f"chop_{d}" for d in ("convex", "mnist_rot", "mnist_rbi", "animals")}  # dataset -> thesis value


def check_classification(results: Path) -> list[Finding]:
    out = []
    for ds, key in CLASSIFY.items():
        t = read_optional(results, f"chop/{ds}/classification_summary.parquet")
        claim = f"CHOP classification accuracy on {ds} ({'Table 3.5' if ds == 'animals' else 'Table 3.3'})"
        if t is None:
            out.append(Finding("3.5", claim, f"{TV.value(key):.1f} %", "-", "absent"))
            continue
        m = t.set_index("method")["accuracy_mean"]
        n_train = int(t["n_train"].iloc[0]) if "n_train" in t else 0
        note = f"{n_train} training images; " if n_train else ""
        if len(m) > 1:
            best = m.drop("chop", errors="ignore").idxmax()
            note += f"best baseline here: {best} {100 * m[best]:.1f} %"
        # an accuracy above the thesis's is the claim met, not missed (convex: 96.5 against 89.7)
        out.append(_rate_finding("3.5", claim, TV.value(key), m.get("chop"), note, above_ok=True))
    return out


def check_gm(results: Path) -> list[Finding]:
    t = read_optional(results, "grasping/evaluation/generative.parquet")
    if t is None:
        return [Finding("5.2", "GM per class (Table 5.2)", "45.8 / 63.2 %", "-", "absent")]
    tot = t[t["class_name"] == "Total"].iloc[0]
    n = f"{int(tot['scenes'])} test scenes"
    return [
        _rate_finding("5.2", "GM average grasp success, all classes (Table 5.2 Total)", 45.8, tot["gm_average"], n),
        _rate_finding("5.2", "GM top-ranked grasp success, all classes (Table 5.2 Total)", 63.2, tot["gm_top"], n),
    ]


def check_simulated(results: Path) -> list[Finding]:
    """5.5: the evaluative networks' simulated evaluation (absent until the networks have run)."""
    out = []
    top = read_optional(results, "grasping/evaluation/top_grasp.parquet")
    for m in ("gm", "gea1", "gea2"):
        claim = f"{m.upper()} top grasp success in simulation (5.5)"
        ours = None
        if top is not None and {"method", "top_rate"} <= set(top.columns):
            hit = top.loc[top["method"] == m, "top_rate"]
            ours = float(hit.iloc[0]) if len(hit) else None
        out.append(_rate_finding("5.5", claim, TV.value(f"{m}_top"), ours))
    conf = read_optional(results, "grasping/evaluation/confusion.parquet")
    for m in ("gea1", "gea2"):
        claim = f"{m.upper()} success-prediction accuracy (5.5, Tables 5.3-5.4)"
        ours, note = None, ""
        if conf is not None and {"method", "accuracy"} <= set(conf.columns):
            hit = conf[conf["method"] == m]
            ours = float(hit["accuracy"].iloc[0]) if len(hit) else None
            if len(hit) and {"gtf_ps", "gtf_pf", "gts_ps", "gts_pf"} <= set(hit.columns):
                r = hit.iloc[0]
                n = r["gts_ps"] + r["gts_pf"] + r["gtf_ps"] + r["gtf_pf"]
                base = (r["gtf_ps"] + r["gtf_pf"]) / n if n else float("nan")
                note = f"{100 * (1 - base):.1f} % of the test grasps succeed (thesis: 49 %)" + SE.prior_note(r)
                if ours is not None and ours <= base + 0.01:
                    note += f"; why: no better than predicting failure everywhere ({100 * base:.1f} %)"
        out.append(_rate_finding("5.5", claim, TV.value(f"{m}_accuracy"), ours, note))
    return out


def check_trial(results: Path) -> list[Finding]:
    t = read_optional(results, "grasping/paired/mcnemar.parquet")
    out = []
    if t is None or t.empty:
        return [Finding("5.6", "paired trial (Table 5.5)", "GM 57.1 %, GEA1 77.6 %, GEA2 75.5 %", "-", "absent")]
    rates: dict[str, tuple[float, int]] = {}
    for _, r in t.iterrows():
        rates.setdefault(r["first"], (r["first_rate"], int(r["scenes"])))
        rates.setdefault(r["second"], (r["second_rate"], int(r["scenes"])))
    why = ""
    gm_rate = rates.get("gm", (None, 0))[0]
    gen = read_optional(results, "grasping/evaluation/generative.parquet")
    if gm_rate is not None and gm_rate < 0.2 and gen is not None:
        avg = float(gen.loc[gen["class_name"] == "Total", "gm_average"].iloc[0])
        why = (f"; why: GM's grasps succeed {100 * avg:.1f} % in this run's simulation (5.2 row), so most pairs "
               "fail with both methods and few are discordant")  # fmt: skip
    for m in ("gm", "gea1", "gea2"):
        ours, n = rates.get(m, (None, 0))
        out.append(_rate_finding("5.6", f"{m.upper()} success in the paired trial (Table 5.5)",
                                 TV.value(f"trial_{m}"), ours,
                                 f"{n} simulated scenes (thesis: 49 robot scenes){why}" if n else "method not run"))  # fmt: skip
    for first in ("gea1", "gea2"):
        row = t[(t["first"] == first) & (t["second"] == "gm")]
        claim = f"{first.upper()} beats GM, two-tailed McNemar (Table 5.5)"
        thesis = f"b = {15 if first == 'gea1' else 14}, c = 5, p = {TV.value(f'p_{first}_gm'):.4f}"
        if row.empty:
            out.append(Finding("5.6", claim, thesis, "-", "absent", "the evaluative networks are not in this run"))
            continue
        r = row.iloc[0]
        better = r["first_only"] > r["second_only"]
        # The thesis's GEA2 result was itself short of 0.05 (p = 0.0665, "comes close"): 0.1 for it.
        alpha = 0.05 if first == "gea1" else 0.10
        verdict = "reproduced" if better and r["p_chi2_cc"] < alpha else "not reproduced"
        if verdict != "reproduced" and r["power_thesis_effect"] < 0.8:
            verdict = "inconclusive"  # too few scenes to detect the thesis's effect at all
        out.append(Finding("5.6", claim, thesis,
                           f"b = {int(r['first_only'])}, c = {int(r['second_only'])}, p = {r['p_chi2_cc']:.4f} "
                           f"(exact {r['p_exact']:.4f})", verdict,
                           f"power for the thesis's effect at {int(r['scenes'])} scenes: "
                           f"{100 * r['power_thesis_effect']:.0f} %"))  # fmt: skip
    return out


SECTIONS: list[Section] = [
    Section("3.4", "3.4 Vocabulary growth and OR-node grouping", "Figures 3.10-3.12, Section 3.4.4",
            tables=[("chop/growth/*.md", "growth per unit (Figures 3.10-3.12 in numbers)"),
                    ("chop/or_ablation.md", "OR grouping ablation (3.4.4)")],
            figures=[("chop/growth/classes.png", "Figure 3.10 counterpart: growth with the number of classes"),
                     ("chop/growth/objects.png", "Figure 3.11 counterpart: growth with the number of objects"),
                     ("chop/growth/views.png", "Figure 3.12 counterpart: growth with the number of views"),
                     ("chop/*/vocabulary/layer2.png", "Figure 3.1 counterpart: learned parts of layer 2")],
            values=["text"], check=check_growth),
    Section("3.4.5", "3.4.5 Shape retrieval", "Tables 3.1, 3.2",
            tables=[("chop/*/retrieval.md", "top-k retrieval (Table 3.1 layout) and bullseye (Table 3.2 layout)")],
            figures=[("chop/*/inspection.png", "inferred realisations on test images (Figure 3.3 counterpart)")],
            values=["Table 3.1", "Table 3.2"], check=check_retrieval),
    Section("3.5", "3.5 Shape classification", "Tables 3.3, 3.4, 3.5",
            tables=[("chop/classification_summary.md", "accuracy, mean +- std over the repeats (Tables 3.3, 3.5)"),
                    ("chop/table_3_3.md", "Table 3.3 layout: its five published rows beside this run's methods")],
            figures=[("shapes/*/contact_sheet.png", "the shape datasets of 3.5.1 and 3.5.3")],
            values=["Table 3.3", "Table 3.4", "Table 3.5"], check=check_classification),
    Section("5.2", "5.2 The generative model GM, per class", "Table 5.2 (printed in 5.5), Figure 5.3",
            tables=[("grasping/evaluation/generative.md", "Table 5.2 counterpart: GM vs random on the test scenes"),
                    ("grasping/failures/failures.md", "where the grasps fail, per class and type, GM and random"),
                    ("grasping/demo_check/demo_check.md", "the demonstrations re-executed under pose noise")],
            figures=[("grasping/evaluation/generative.png", "Table 5.2 counterpart as a chart"),
                     ("grasping/failures/failures.png", "the failure split per class and type (bar 1 GM, 2 random)"),
                     ("grasping/demos.png", "Figure 5.3 counterpart: the demonstrated grasps")],
            values=["Table 5.2"], check=check_gm),
    Section("5.4", "5.3-5.4 Simulated data", "Figures 5.4, 5.7, 5.8, 5.10",
            figures=[("objects/gallery.png", "Figure 5.7 counterpart: the object set"),
                     ("objects/gallery_imported.png", "imported meshes as given and as imported, each repair under it"),
                     ("objects/decompositions.png", "Figure 5.10 counterpart: convex decompositions"),
                     ("grasping/views/test/0_colourised.png", "Figure 5.4 counterpart: colourised depth images"),
                     ("grasping/views/test/0_cameras.png", "Figure 5.8 counterpart: camera poses")]),
    Section("5.5", "5.5 Simulated evaluation of GEA1 and GEA2 (and GEA-L, beyond the thesis)", "Tables 5.3, 5.4, Figure 5.12",
            tables=[("grasping/evaluation/simulation.md",
                     "Tables 5.3-5.4 counterpart and the top-grasp success of GM, GEA1, GEA2 (and GEA-L)"),
                    ("grasping/evaluation/ranking_diagnostics.md", "why re-ranking helps or not: AUC, top-k, oracle")],
            figures=[("grasping/evaluation/rank_curve.png", "Figure 5.12 counterpart: success vs rank"),
                     ("grasping/evaluation/per_class.png", "top-grasp success per class (Table 5.2's layout)"),
                     ("grasping/models/*_learning_curve.png", "training curves of EM1, EM2 and EM-L (Eq. 5.9)"),
                     ("grasping/evaluation/ranking_diagnostics.png", "ranking diagnostics: AUC and top-k")],
            values=["Table 5.3", "Table 5.4", "text"], check=check_simulated),
    Section("5.6", "5.6 The paired trial", "Table 5.5, Figure 5.14",
            tables=[("grasping/paired/mcnemar.md", "Table 5.5 counterpart: 2 x 2 tables and McNemar tests")],
            figures=[("grasping/paired/disagreements.png", "Figure 5.14 counterpart: where the methods disagree")],
            values=["Table 5.5"], check=check_trial),
    Section("6.3", "6.3 A CNN initialised from CHOP's parts (the hybrid, beyond the thesis)", "Section 6.3 (a proposal)",
            tables=[("chop/hybrid/hybrid.md", "epochs to the validation target and test accuracy, CHOP vs random start")],
            figures=[("chop/hybrid/curves.png", "validation accuracy per epoch, each seed and the mean")],
            check=check_hybrid),
    Section("time", "Where the time goes", "none: the run's own cost (stage_profile, pipeline.reporting.profile)",
            tables=[("profile/stages.md", "wall and CPU seconds per stage, from every job's benchmark file")],
            figures=[("profile/stages.png", "wall and CPU seconds per stage (the report itself is not in it)")]),
]  # fmt: skip


# ----------------------------------------------------------------------------------------------
# HTML
# ----------------------------------------------------------------------------------------------
def _esc(x: object) -> str:
    return html.escape(str(x))


def _md_table_html(text: str) -> str:
    """Markdown (headings, pipe tables, paragraphs) -> simple HTML; enough for the stages' `.md` views."""
    out, rows = [], []

    def flush():
        if rows:
            head, *body = rows
            out.append("<table><tr>" + "".join(f"<th>{_esc(c)}</th>" for c in head) + "</tr>"
                       + "".join("<tr>" + "".join(f"<td>{_esc(c)}</td>" for c in r) + "</tr>" for r in body)
                       + "</table>")  # fmt: skip
            rows.clear()

    for line in text.splitlines():
        s = line.strip()
        if s.startswith("|"):
            cells = [c.strip() for c in s.strip("|").split("|")]
            if not all(set(c) <= set(":- ") for c in cells):
                rows.append(cells)
            continue
        flush()
        if s.startswith("#"):
            level = min(len(s) - len(s.lstrip("#")) + 2, 5)
            out.append(f"<h{level}>{_esc(s.lstrip('#').strip())}</h{level}>")
        elif s:
            out.append(f"<p class=meta>{_esc(s.lstrip('- '))}</p>")
    flush()
    return "\n".join(out)


def _thesis_html(section: Section) -> str:
    """The thesis's values of the section's tables (a "text" entry: numbers printed in the section's prose)."""
    t = TV.table()
    sel = t[t["table"].isin(section.values) & ((t["table"] != "text") | t["section"].str.startswith(section.sid))]
    if sel.empty:
        return ""
    rows = "".join(
        f"<tr><td>{_esc(r.table)}</td><td>{_esc(r.description)}</td><td>{r.value:.4g} {_esc(r.unit)}</td></tr>"
        for r in sel.itertuples()
    )
    extra = ""
    if "Table 5.5" in section.values:  # the 2 x 2 tables themselves, in the thesis's layout
        for (first, second), t in TV.TABLE_5_5.items():
            f, g = first.upper(), second.upper()
            extra += (f"<table><tr><th>{f} \\ {g}</th><th># succs</th><th># fails</th></tr>"
                      f"<tr><td># succs</td><td>{t[0][0]}</td><td>{t[0][1]}</td></tr>"
                      f"<tr><td># fails</td><td>{t[1][0]}</td><td>{t[1][1]}</td></tr></table>")  # fmt: skip
    return (f"<h4>Thesis (published)</h4><table><tr><th>where</th><th>what</th><th>value</th></tr>{rows}</table>"
            + extra)  # fmt: skip


def _findings_html(findings: Sequence[Finding], with_section: bool = False) -> str:
    cls = {"reproduced": "reproduced", ABOVE: "reproduced", "not reproduced": "not"}
    head = ("<th>section</th>" if with_section else "") + "<th>claim</th><th>thesis</th><th>this run</th>" \
        "<th>verdict</th><th>note</th>"  # fmt: skip
    body = "".join(
        f"<tr class={cls.get(f.verdict, 'other')}>" + (f"<td>{_esc(f.section)}</td>" if with_section else "")
        + f"<td>{_esc(f.claim)}</td><td>{_esc(f.thesis)}</td><td>{_esc(f.ours)}</td><td>{_esc(f.verdict)}</td>"
        f"<td>{_esc(f.note)}</td></tr>"
        for f in findings
    )  # fmt: skip
    return f"<table><tr>{head}</tr>{body}</table>"


def summary(findings: Sequence[Finding]) -> dict[str, int]:
    """Counts of findings per verdict."""
    out: dict[str, int] = {}
    for f in findings:
        out[f.verdict] = out.get(f.verdict, 0) + 1
    return out


def summary_markdown(findings: Sequence[Finding]) -> str:
    """The summary as Markdown (what the README shows)."""
    lines = ["| section | claim | thesis | this run | verdict | note |", "| --- | --- | --- | --- | --- | --- |"]
    lines += [f"| {f.section} | {f.claim} | {f.thesis} | {f.ours} | {f.verdict} | {f.note} |" for f in findings]
    return "\n".join(lines) + "\n"


def section_html(section: Section, results: Path, out: Path) -> tuple[str, list[Finding]]:
    parts = [f"<h2 id='s{section.sid}'>{_esc(section.title)}</h2>",
             f"<div class=meta>Thesis counterpart: {_esc(section.thesis)}</div>"]  # fmt: skip
    findings = section.check(results) if section.check else []
    tables = [(p, cap) for pat, cap in section.tables for p in sorted(results.glob(pat))]
    figures = [(p, cap) for pat, cap in section.figures for p in sorted(results.glob(pat))]
    if not tables and not figures:
        parts.append("<p class=absent>The artifacts of this section are not in this run (a profile or a partial "
                     "DAG that does not build them); nothing to compare.</p>")  # fmt: skip
    if findings:
        parts.append(_findings_html(findings))
    ours = "".join(f"<h4>{_esc(cap)} <span class=meta>({_esc(p.relative_to(results))})</span></h4>"
                   f"{_md_table_html(p.read_text())}" for p, cap in tables)  # fmt: skip
    thesis = _thesis_html(section)
    if ours or thesis:
        parts.append(f"<div class=side><div><h4>This run</h4>{ours or '<p class=absent>absent</p>'}</div>"
                     f"<div>{thesis}</div></div>")  # fmt: skip
    if figures:
        parts.append("<div class=figs>")
        for p, cap in figures:
            src = os.path.relpath(p, out.parent)
            parts.append(f"<figure><a href='{src}'><img src='{src}' loading=lazy></a>"
                         f"<figcaption>{_esc(cap)} ({_esc(p.relative_to(results))})</figcaption></figure>")  # fmt: skip
        parts.append("</div>")
    return "\n".join(parts), findings


def _table_html(path: Path, rows: int) -> str:
    pf = pq.ParquetFile(path)
    n = pf.metadata.num_rows
    schema = pf.schema_arrow
    shown = [f.name for f in schema if not str(f.type).startswith(("binary", "large_binary"))]
    head = pf.read_row_group(0, columns=shown).slice(0, rows).to_pandas() if pf.num_row_groups else None
    meta = read_metadata(path)
    prov = ", ".join(f"{k} {meta[k]}" for k in ("version", "config_hash", "seed") if meta.get(k))
    cols = ", ".join(f"{f.name}: {f.type}" for f in schema)
    body = head.to_html(index=False, border=0, float_format=lambda v: f"{v:.4g}") if head is not None else ""
    return (
        f"<h3>{html.escape(str(path))}</h3><div class=meta>{n} rows; {html.escape(prov)}</div>"
        f"<details><summary class=meta>schema</summary><div class=meta>{html.escape(cols)}</div></details>{body}"
    )


def appendix_html(results: Path, out: Path, rows: int = 8, skip: tuple[str, ...] = ()) -> str:
    """Every PNG/SVG figure, Markdown table and Parquet table under `results`, by stage folder."""
    sections: dict[str, list[Path]] = {}
    for path in sorted(results.rglob("*")):
        rel = path.relative_to(results)
        if not path.is_file() or rel.parts[0] in skip or path.name.startswith("."):
            continue
        if path.suffix in {".png", ".svg", ".parquet", ".md"}:
            sections.setdefault(rel.parts[0], []).append(path)
    parts = ["<h2 id='appendix'>Appendix: every artifact of the run</h2><nav>"
             + "".join(f"<a href='#a-{s}'>{s}</a>" for s in sections) + "</nav>"]  # fmt: skip
    for name, files in sections.items():
        parts.append(f"<h2 id='a-{name}'>{html.escape(name)}</h2>")
        figs = [p for p in files if p.suffix in {".png", ".svg"}]
        if figs:
            parts.append("<div class=figs>")
            for p in figs:
                src = os.path.relpath(p, out.parent)
                parts.append(f"<figure><a href='{src}'><img src='{src}' loading=lazy></a>"
                             f"<figcaption>{html.escape(str(p.relative_to(results)))}</figcaption></figure>")  # fmt: skip
            parts.append("</div>")
        for p in files:
            if p.suffix == ".md":
                parts.append(
                    f"<h3>{html.escape(str(p.relative_to(results)))}</h3><pre>{html.escape(p.read_text())}</pre>"
                )
            elif p.suffix == ".parquet" and not p.with_suffix(".md").exists():
                parts.append(_table_html(p, rows))
    return "\n".join(parts)


def build_report(
    results: str | Path,
    out: str | Path,
    title: str,
    rows: int = 8,
    skip: tuple[str, ...] = (),
    summary_md: str | Path | None = None,
) -> Path:
    """Write `out` (HTML): the summary, the thesis's sections (`SECTIONS`), the appendix; `summary_md` (optional)
    gets the summary as Markdown."""
    results, out = Path(results), Path(out)
    bodies, findings = [], []
    for sec in SECTIONS:
        body, f = section_html(sec, results, out)
        bodies.append(body)
        findings += f
    counts = summary(findings)
    nav = (
        "<nav>"
        + "".join(f"<a href='#s{s.sid}'>{_esc(s.sid)}</a>" for s in SECTIONS)
        + "<a href='#appendix'>appendix</a></nav>"
    )
    head = [
        f"<h1>{html.escape(title)}</h1>",
        nav,
        "<h2 id='summary'>Summary: what reproduced</h2>",
        "<p>" + ", ".join(f"{v} {k}" for k, v in sorted(counts.items())) + f" (tolerance for rates: "
        f"{TOLERANCE_PTS:.0f} percentage points; directions for ablations).</p>",
        _findings_html(findings, with_section=True),
    ]
    page = f"<!doctype html><meta charset=utf-8><title>{html.escape(title)}</title><style>{STYLE}</style>" + "\n".join(
        head + bodies + [appendix_html(results, out, rows, skip)]
    )
    with atomic_path(out, suffix=".html") as tmp:
        tmp.write_text(page)
    if summary_md is not None:
        with atomic_path(summary_md, suffix=".md") as tmp:
            tmp.write_text(f"# Report summary: {title}\n\n" + summary_markdown(findings))
    return out
