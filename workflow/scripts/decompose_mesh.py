# decompose_mesh[object_id]: CoACD convex parts and the standalone MuJoCo model (Section 5.4, Figure 5.10).
import json
from pathlib import Path

from pipeline.core.io import Stage, write_json
from pipeline.objects.decompose import convex_decomposition, drop_test, write_asset
from pipeline.objects.meshes import load_mesh

oid = snakemake.wildcards.object_id
stage = Stage(snakemake, "decompose_mesh", oid)
info = json.loads(Path(snakemake.input.info).read_text())  # the catalogue row, written by make_objects
mesh = load_mesh(snakemake.input.mesh)
dec = convex_decomposition(mesh, snakemake.params.coacd)
stats = write_asset(oid, info["class_name"], dec, Path(snakemake.output.model).parent)
stats["drop"] = drop_test(snakemake.output.model)  # the model must come to rest on a table without exploding
write_json(stats, snakemake.output.stats)
stage.log.info("%s (%s): %d parts in %.2f s; drop test %s", oid, info["class_name"], stats["n_parts"],
               stats["seconds"], stats["drop"])  # fmt: skip
