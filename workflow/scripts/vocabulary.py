"""vocabulary[dataset]: the whole vocabulary Omega as tables (Section 3.1; docs/chop-format.md)."""

import json
from dataclasses import asdict
from pathlib import Path

import pandas as pd
import pyarrow as pa

from pipeline.chop import layers as chop
from pipeline.chop import vocabulary
from pipeline.core.io import Stage, atomic_path, derive_seed, read_parquet

smk = snakemake  # noqa: F821 (injected by Snakemake)
dataset = smk.wildcards.dataset
stage = Stage(smk, "vocabulary", dataset)
p = chop.Params.from_dict({**smk.params.chop, "seed": derive_seed(int(stage.config["seed"]), "mine_layer", dataset)})

l1 = read_parquet(smk.input.layer1)
r1 = chop.layer1_realisations(l1[l1.split == "train"])
mined = [read_parquet(f) for f in smk.input.parts]
mined = [m for m in mined if len(m)]
parts = pd.concat(
    [vocabulary.layer1_parts(r1.part, p.theta)] + [m.drop(columns="descriptor") for m in mined], ignore_index=True
)
or_groups = (
    pd.concat([m[vocabulary.OR_GROUPS_SCHEMA.names] for m in mined], ignore_index=True) if mined else pd.DataFrame()
)
modes = pd.concat([read_parquet(f) for f in smk.input.modes], ignore_index=True)
reals = [chop.realisations_table(r1, 1)] + [
    pa.Table.from_pandas(read_parquet(f).drop(columns="support"), preserve_index=False) for f in smk.input.realisations
]
status = [json.loads(Path(f).read_text()) for f in smk.input.status]

stage.write_parquet(vocabulary.table(parts, vocabulary.PARTS_SCHEMA), smk.output.parts, chop_params=asdict(p))
stage.write_parquet(vocabulary.table(modes, vocabulary.MODES_SCHEMA), smk.output.modes)
stage.write_parquet(
    pa.concat_tables([t.cast(vocabulary.REALISATIONS_SCHEMA) for t in reals]),
    smk.output.realisations,
    vocabulary.REALISATIONS_SCHEMA,
)
stage.write_parquet(vocabulary.table(or_groups, vocabulary.OR_GROUPS_SCHEMA), smk.output.or_groups)

per_layer = parts.groupby("layer").agg(parts=("part", "size"), realisations=("n_realisations", "sum"))
lines = [
    f"# CHOP vocabulary of {dataset}",
    "",
    f"{len(per_layer)} layers; parameters: `{json.dumps(asdict(p))}`",
    "",
    "| layer | parts | realisations | mining seconds (this layer -> next) |",
    "| --- | --- | --- | --- |",
]
for layer, row in per_layer.iterrows():
    sec = next((sum(s.get("seconds", {}).values()) for s in status if s["layer"] == layer), float("nan"))
    lines.append(f"| {layer} | {row.parts} | {row.realisations} | {sec:.2f} |")
lines += ["", f"Stopped: {status[-1].get('reason')}"]
with atomic_path(smk.output.summary) as tmp:
    tmp.write_text("\n".join(lines) + "\n")
stage.log.info("\n".join(lines))
