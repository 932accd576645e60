"""vocabulary_pictures[dataset]: an index page of the per-layer pictures and the vocabulary summary."""

from pathlib import Path

from pipeline.core.atomic import atomic_path
from pipeline.core.stage import Stage

smk = snakemake  # noqa: F821 (injected by Snakemake)
stage = Stage(smk, "vocabulary_pictures", smk.wildcards.dataset)
out = Path(smk.output.index)
lines = [Path(smk.input.summary).read_text(), ""]
lines += [f"![layer {i + 1}]({Path(f).name})" for i, f in enumerate(smk.input.figures)]
with atomic_path(out) as tmp:
    tmp.write_text("\n".join(lines) + "\n")
stage.log.info("%d layer pictures", len(smk.input.figures))
