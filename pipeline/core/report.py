"""The report (docs/architecture.md section 2.3): one HTML page with every figure and table of a run.

Figures are linked, not copied (they sit beside the report under `results/`); each Parquet table is shown
as its schema, its provenance metadata and its first rows, so a person can browse a run without Python.
Tables that a stage also renders as Markdown (`*.md` beside the Parquet) are shown in that form.
"""

from __future__ import annotations

import html
import os
from pathlib import Path

import pyarrow.parquet as pq

from pipeline.core.io import atomic_path, read_metadata

STYLE = """
body{font-family:system-ui,sans-serif;max-width:1200px;margin:2em auto;padding:0 1em;color:#222}
h2{border-bottom:2px solid #ccc;margin-top:2em} h3{margin-bottom:.2em}
table{border-collapse:collapse;font-size:12px;margin:.5em 0} td,th{border:1px solid #ddd;padding:2px 6px}
th{background:#f3f3f3} .meta{color:#666;font-size:12px} img{max-width:100%;border:1px solid #eee}
.figs{display:flex;flex-wrap:wrap;gap:12px} .figs figure{margin:0;max-width:560px}
figcaption{font-size:12px;color:#555} nav a{margin-right:1em}
"""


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


def build_report(results: str | Path, out: str | Path, title: str, rows: int = 8, skip: tuple[str, ...] = ()) -> Path:
    """Write `out` (HTML) covering every PNG/SVG figure, Markdown table and Parquet table under `results`."""
    results, out = Path(results), Path(out)
    sections: dict[str, list[Path]] = {}
    for path in sorted(results.rglob("*")):
        rel = path.relative_to(results)
        if not path.is_file() or rel.parts[0] in skip or path.name.startswith("."):
            continue
        if path.suffix in {".png", ".svg", ".parquet", ".md"}:
            sections.setdefault(rel.parts[0], []).append(path)
    parts = [f"<h1>{html.escape(title)}</h1><nav>" + "".join(f"<a href='#{s}'>{s}</a>" for s in sections) + "</nav>"]
    for name, files in sections.items():
        parts.append(f"<h2 id='{name}'>{html.escape(name)}</h2>")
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
    page = f"<!doctype html><meta charset=utf-8><title>{html.escape(title)}</title><style>{STYLE}</style>" + "\n".join(
        parts
    )
    with atomic_path(out, suffix=".html") as tmp:
        tmp.write_text(page)
    return out
