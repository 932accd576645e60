"""vocabulary[dataset]: the whole vocabulary Omega as tables (Section 3.1; docs/chop-format.md), assembled from
the per-layer mine_layer outputs by pipeline.chop.vocabulary.assemble, plus its summary."""

from dataclasses import asdict

from pipeline.chop import vocabulary
from pipeline.chop.layers import Params
from pipeline.core.atomic import atomic_path
from pipeline.core.formats import read_json, read_parquet
from pipeline.core.seeds import derive_seed
from pipeline.core.stage import Stage

smk = snakemake  # noqa: F821 (injected by Snakemake)
dataset = smk.wildcards.dataset
stage = Stage(smk, "vocabulary", dataset)
seed = derive_seed(int(stage.config["seed"]), "mine_layer", dataset)  # the seed the mine_layer jobs learned with
p = Params.from_dict({**smk.params.chop, "seed": seed})

omega = vocabulary.assemble(
    read_parquet(smk.input.layer1),
    [read_parquet(f) for f in smk.input.parts],
    [read_parquet(f) for f in smk.input.modes],
    [read_parquet(f) for f in smk.input.realisations],
    p.theta,
)
stage.write_parquet(omega["parts"], smk.output.parts, chop_params=asdict(p))
stage.write_parquet(omega["modes"], smk.output.modes)
stage.write_parquet(omega["realisations"], smk.output.realisations, vocabulary.REALISATIONS_SCHEMA)
stage.write_parquet(omega["or_groups"], smk.output.or_groups)

status = [read_json(f) for f in smk.input.status]
lines = vocabulary.summary(dataset, omega["parts"], status, p)
with atomic_path(smk.output.summary) as tmp:
    tmp.write_text("\n".join(lines) + "\n")
stage.log.info("\n".join(lines))
