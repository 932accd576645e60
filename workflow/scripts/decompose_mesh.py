# decompose_mesh[object_id]: the object's mesh.obj from the bundle, CoACD convex parts and the standalone MuJoCo
# model (Section 5.4, Figure 5.10).
from pathlib import Path

from pipeline.core.formats import write_json
from pipeline.core.stage import Stage
from pipeline.objects.decompose import convex_decomposition, drop_test, write_asset
from pipeline.objects.meshes import load_mesh, write_mesh_text
from pipeline.objects.objectset import load_bundle

oid = snakemake.wildcards.object_id
stage = Stage(snakemake, "decompose_mesh", oid)
row = load_bundle(snakemake.input.meshes, [oid]).iloc[0]
expected = snakemake.params.mesh_sha256  # the catalogue's digest: its change is what reruns this job
if expected and row.mesh_sha256 != expected:
    raise ValueError(f"{snakemake.input.meshes}: the mesh of {oid} is not the catalogue's ({expected[:12]}...)")
write_mesh_text(row.obj, snakemake.output.mesh)
mesh = load_mesh(snakemake.output.mesh)  # decomposed as a reader of mesh.obj sees it
dec = convex_decomposition(mesh, snakemake.params.coacd)
stats = write_asset(oid, row.class_name, dec, Path(snakemake.output.model).parent)
stats["drop"] = drop_test(snakemake.output.model)  # the model must come to rest on a table without exploding
write_json(stats, snakemake.output.stats)
stage.log.info("%s (%s): %d parts in %.2f s; drop test %s", oid, row.class_name, stats["n_parts"],
               stats["seconds"], stats["drop"])  # fmt: skip
