"""growth[experiment]: vocabulary size, MDL of the top parts and inference time as classes / objects / views
grow, against the linear baseline (Sections 3.4.1-3.4.3, Figures 3.10-3.12)."""

from pipeline.chop import layers as chop
from pipeline.chop import testing as chop_infer
from pipeline.core.io import Stage, save_figure
from pipeline.core.tables import to_markdown, write_markdown
from pipeline.experiments import growth
from pipeline.shapes.datasets import load_images

smk = snakemake  # noqa: F821 (injected by Snakemake)
exp = smk.wildcards.experiment
stage = Stage(smk, "growth", exp)
g, use_objects = smk.params.growth, smk.params.use_objects
params = chop.Params.from_dict({**smk.params.chop, "seed": stage.seed % 2**31})
animals = load_images(smk.input.animals)
meta, images = chop_infer.combine_shapes([animals] + ([load_images(smk.input.objects)] if use_objects else []))
rng = stage.rng()
if exp == "classes":
    source = "animals + objects" if use_objects else "animals"
    units = growth.class_units(meta, images, g["units"], g["images_per_class"], g["test_images"], rng)
elif use_objects:
    source = f"objects ({g['object_class']})"
    select = growth.object_units if exp == "objects" else growth.view_units
    units = select(meta, images, g["units"], g["object_class"], g["test_images"], rng)
elif exp == "objects":
    source = f"animals ({g['animal_class']}: each picture one object)"
    units = growth.object_units(meta, images, g["units"], g["animal_class"], g["test_images"], rng)
else:
    source = f"{growth.STAND_IN_VIEWS}: {g['animal_class']}"
    stage.log.warning(
        "views: object silhouettes are not used (chop_eval.use_objects / shapes.datasets); "
        "running the stand-in: in-plane rotations of one %s silhouette",
        g["animal_class"],
    )
    units = growth.rotation_units(meta, images, g["units"], g["animal_class"], g["test_images"], rng)

learn = lambda train: chop_infer.learn_vocabulary(train, params)[:2]  # noqa: E731
df = growth.run(exp, source, units, learn, chop_infer.infer_time, g["top_parts"], stage.log.info)
stage.write_parquet(df, smk.output.table, growth.GROWTH_SCHEMA, source=source)
save_figure(growth.plot(df, f"growth with the number of {exp} ({source})"), smk.output.figure)
view = df.pivot_table(index="unit", columns="layer", values="n_parts")
view.columns = ["parts (all)" if l == 0 else f"parts L{l}" for l in view.columns]
per_unit = df[df.layer == 0].set_index("unit")
view = (
    per_unit[["n_train", "mdl_top", "inference_ms"]].join(view).join(per_unit.n_parts_baseline.rename("linear (all)"))
)
write_markdown(to_markdown(view.reset_index(), f"Growth with the number of {exp}: {source}", 3), smk.output.view)
