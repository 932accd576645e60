"""What the rule files compute while Snakemake builds the DAG: input functions, the targets of `all`, and the slice
of the config that each rule passes in `params:`.

This is workflow code, not science: it knows rule names, checkpoints and the config's layout, so it lives beside the
rules rather than in `pipeline/` (which never imports Snakemake). It is a plain module, not a `.smk` file, because
`snakemake --lint` objects to a file that mixes rules and functions; `common.smk` puts this folder on `sys.path`
and imports it as `dag`.

Conventions:
- every stage family has `<family>_targets(config, rules) -> list[str]`, called at the end of its rule file as
  `TARGETS["<family>"] = dag.<family>_targets(config, rules)`;
- paths come from `rules.<name>.output.<key>` (wildcards filled with `fmt` or `expand` below, which take
  storage-flagged outputs too), never from strings repeated here;
- `params:` get only the config keys their script reads (see `pick`): Snakemake reruns a job when its params change,
  so a whole section would rerun it whenever any key of that section changed.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any

from snakemake.io import expand as _expand

from pipeline.core.config import get

#: The run's `--default-storage-prefix` when a default storage provider is set (common.smk sets it; e.g. the
#: Kubernetes profile), else None. Rule outputs are then storage-flagged; the targets and input functions below
#: work on the plain patterns, and Snakemake maps plain paths to the default storage again.
STORAGE_PREFIX: str | None = None


def plain(pattern: Any) -> Any:
    """A rule output's pattern without a default-storage flag (the path as the rule file writes it)."""
    obj = getattr(pattern, "flags", {}).get("storage_object")
    if obj is None:
        return pattern
    query, prefix = str(obj.query), (STORAGE_PREFIX or "").rstrip("/")
    return query[len(prefix) + 1 :] if prefix and query.startswith(prefix + "/") else query


def expand(patterns: Any, **wildcards: Any) -> list[str]:
    """snakemake.io.expand over `plain` patterns (expand refuses flagged ones)."""
    many = isinstance(patterns, (list, tuple))
    return _expand([plain(p) for p in patterns] if many else plain(patterns), **wildcards)


def fmt(pattern: Any, **wildcards: Any) -> str:
    """One rule output with its wildcards filled (`str.format` of the plain pattern)."""
    return str(plain(pattern)).format(**wildcards)


def pick(config: Mapping[str, Any], section: str, keys: Iterable[str]) -> dict[str, Any]:
    """The given keys of the config section `section`, as a nested dict; a dotted key ("physics.timestep") keeps
    one entry of a subsection. `pick(config, "sim", ["threads", "physics.timestep"])` ->
    `{"threads": 2, "physics": {"timestep": 0.004}}`."""
    out: dict[str, Any] = {}
    for key in keys:
        *parents, leaf = key.split(".")
        node = out
        for p in parents:
            node = node.setdefault(p, {})
        node[leaf] = get(config, f"{section}.{key}")
    return out


# ------------------------------------------------------------------ shapes (Part I datasets)
def shape_inputs(config: Mapping[str, Any], resources: str, dataset: str) -> list[str]:
    """The real files a shape dataset reads, so a changed file reruns `prepare_shapes`."""
    from pipeline.shapes.datasets import DATASET_FILES

    if dataset in DATASET_FILES:
        return [f"{resources}/{rel}" for rel in DATASET_FILES[dataset]]
    custom = get(config, "shapes.custom").get(dataset)
    if custom is None:
        raise ValueError(
            f"shape dataset {dataset!r} is neither built in ({', '.join(DATASET_FILES)}, objects) "
            "nor defined under shapes.custom"
        )
    return [custom["csv"]]


def shapes_targets(config: Mapping[str, Any], rules: Any) -> list[str]:
    """Every dataset of `shapes.datasets`: its images table and contact sheet (`objects` comes from the object
    stages, at the same paths)."""
    datasets = list(get(config, "shapes.datasets"))
    return expand(rules.prepare_shapes.output.table, dataset=datasets) + expand(
        rules.prepare_shapes.output.sheet, dataset=datasets
    )


# ------------------------------------------------------------------ CHOP learning (Sections 3.1-3.3, Algorithm 1)
# The number of layers is decided by the data: `mine_layer[dataset, layer]` is a checkpoint whose status.json says
# whether a next layer was found; the functions below walk the checkpoints from layer 1 upward.

CHOP_DAG_KEYS = ("datasets",)  # keys of `chop` that decide which jobs exist, not what a job computes


def chop_params(config: Mapping[str, Any]) -> dict[str, Any]:
    """The `chop` keys the learning scripts read: they build `pipeline.chop.layers.Params.from_dict`, which takes
    every learning parameter, so everything but `datasets` (adding a dataset must not rerun the others)."""
    return {k: v for k, v in get(config, "chop").items() if k not in CHOP_DAG_KEYS}


def chop_datasets(config: Mapping[str, Any]) -> list[str]:
    """`chop.datasets` that are also prepared (order kept)."""
    prepared = set(get(config, "shapes.datasets"))
    return [d for d in get(config, "chop.datasets") if d in prepared]


def mine_inputs(rules: Any, wildcards: Any) -> dict[str, str]:
    """Inputs of mining layer l: layer-1 features for l = 1, else the previous step's realisations, label
    projections and status (which records |R^1|, the width of the supports)."""
    layer = int(wildcards.layer)
    if layer == 1:
        return {"layer1": fmt(rules.extract_features.output.table, dataset=wildcards.dataset)}
    prev = rules.mine_layer.output
    return {
        key: fmt(getattr(prev, key), dataset=wildcards.dataset, layer=layer - 1)
        for key in ("realisations", "projections", "status")
    }


def _status(path: str) -> dict[str, Any]:
    """A mining step's status.json, its seal checked (imported here: pipeline.core.formats is heavy for DAG start-up)."""
    from pipeline.core.formats import read_json

    return read_json(path)


def mined_layers(checkpoints: Any, dataset: str) -> list[Any]:
    """The outputs of every mining step that ran (layer 1, 2, ...), resolving the checkpoints in order."""
    outs, layer = [], 1
    while True:
        out = checkpoints.mine_layer.get(dataset=dataset, layer=str(layer)).output
        outs.append(out)
        if not _status(out.status).get("continue", False):
            return outs
        layer += 1


def n_layers(checkpoints: Any, dataset: str) -> int:
    """L: layer 1 plus one layer per mining step that found parts."""
    steps = mined_layers(checkpoints, dataset)
    return 1 + sum(_status(o.status).get("n_parts", 0) > 0 for o in steps)


def layer_files(checkpoints: Any, key: str, wildcards: Any) -> list[str]:
    """Output `key` of every mining step of the dataset (an input function of `vocabulary`)."""
    return [str(getattr(o, key)) for o in mined_layers(checkpoints, wildcards.dataset)]


def vocabulary_figures(checkpoints: Any, rules: Any, wildcards: Any) -> list[str]:
    """One `draw_vocabulary_layer` figure per layer of the dataset's vocabulary (Figure 3.1)."""
    figure = rules.draw_vocabulary_layer.output.figure
    return [
        fmt(figure, dataset=wildcards.dataset, layer=layer)
        for layer in range(1, n_layers(checkpoints, wildcards.dataset) + 1)
    ]


def chop_targets(config: Mapping[str, Any], rules: Any) -> list[str]:
    """Every learned vocabulary: its parts table and the index of its pictures."""
    return expand(
        [rules.vocabulary.output.parts, rules.vocabulary_pictures.output.index],
        dataset=chop_datasets(config),
    )


# ------------------------------------------------------------------ CHOP evaluation (Sections 3.2.2, 3.4, 3.5)
GROWTH_KEYS = ("units", "images_per_class", "test_images", "top_parts", "object_class", "animal_class")


def growth_params(config: Mapping[str, Any]) -> dict[str, Any]:
    """The `chop_eval.growth` keys the growth script reads: all but `experiments`, which decides which jobs exist."""
    return pick(config, "chop_eval.growth", GROWTH_KEYS)


def use_objects(config: Mapping[str, Any]) -> bool:
    """`chop_eval.use_objects`, where null means: is `objects` among the prepared shape datasets?"""
    flag = get(config, "chop_eval.use_objects")
    return ("objects" in get(config, "shapes.datasets")) if flag is None else bool(flag)


def chop_eval_datasets(config: Mapping[str, Any], key: str) -> list[str]:
    """`chop_eval.<key>` datasets that are also inferred and have a learned vocabulary (order kept)."""
    inferred = set(get(config, "chop_eval.infer_datasets")) & set(chop_datasets(config))
    return [d for d in get(config, f"chop_eval.{key}") if d in inferred]


def growth_inputs(config: Mapping[str, Any], rules: Any) -> dict[str, str]:
    """The shape tables a growth / OR experiment reads: animals always, object silhouettes when used."""
    out = {"animals": fmt(rules.prepare_shapes.output.table, dataset="animals")}
    if use_objects(config):
        out["objects"] = rules.object_silhouettes.output.table
    return out


def chop_eval_targets(config: Mapping[str, Any], rules: Any) -> list[str]:
    """Inference, retrieval and classification per configured dataset, the cross-dataset classification tables,
    the inspection picture, and the growth and OR experiments (which learn their own vocabularies from animals)."""
    out: list[str] = []
    for rule, key in (
        (rules.infer, "infer_datasets"),
        (rules.retrieve, "retrieve_datasets"),
        (rules.classify, "classify_datasets"),
    ):
        for f in rule.output:
            out += expand(f, dataset=chop_eval_datasets(config, key))
    if chop_eval_datasets(config, "classify_datasets"):
        out += list(rules.classification_tables.output)
    ds = get(config, "chop_eval.inspect.dataset")
    if ds in chop_eval_datasets(config, "infer_datasets"):
        out += expand(rules.inspect_realisations.output.figure, dataset=ds)
    if "animals" in get(config, "shapes.datasets"):
        for f in rules.growth.output:
            out += expand(f, experiment=get(config, "chop_eval.growth.experiments"))
        out += list(rules.or_ablation.output)
    return out


# ------------------------------------------------------------------ objects (Section 5.4)
# `make_objects` is a checkpoint: which objects exist (external meshes may be rejected) is known once it ran, so the
# per-object decomposition jobs are requested through input functions that read its catalogue.


def external_inputs(config: Mapping[str, Any]) -> list[str]:
    """The external mesh CSV when one is configured and every mesh file it names that exists (a changed CSV or
    mesh reruns `make_objects`; a missing or unreadable one is its recorded rejection, not a missing input)."""
    csv = get(config, "objects.external.csv")
    if not csv:
        return []
    try:
        from pipeline.objects.external import read_external_csv

        files = read_external_csv(csv)["file"]
    except (OSError, ValueError):  # make_objects reports it
        return [csv]
    folder = Path(get(config, "objects.external.folder") or ".")
    return [csv, *sorted({str(folder / f) for f in files if f and (folder / f).is_file()})]


def _catalog(path: str) -> Any:
    """The object catalogue, read (and its seal checked) once per version of the file in this process: every
    per-object input and params function asks for it while the DAG is built."""
    st = os.stat(path)
    return _catalog_version(str(path), st.st_mtime_ns, st.st_size)


@functools.lru_cache(maxsize=4)
def _catalog_version(path: str, mtime_ns: int, size: int) -> Any:
    from pipeline.objects.objectset import load_catalog

    return load_catalog(path)


def object_ids(checkpoints: Any) -> list[str]:
    """Every object id of the catalogue (raises Snakemake's IncompleteCheckpointException before it exists)."""
    return _catalog(checkpoints.make_objects.get().output.table)["object_id"].tolist()


def catalog_value(checkpoints: Any, column: str) -> Callable[[Any], str]:
    """A params function: the catalogue's `column` for the job's object, "" while the catalogue does not exist.

    Snakemake records params and reruns a job whose params changed, so `decompose_mesh`'s `mesh_sha256` reruns
    exactly the objects whose mesh changed although its (ancient) bundle input is rewritten with every catalogue.
    """
    from snakemake.exceptions import IncompleteCheckpointException

    def value(wildcards: Any) -> str:
        try:
            table = checkpoints.make_objects.get().output.table
        except IncompleteCheckpointException:  # asked for before make_objects ran: the job is planned again after
            return ""
        cat = _catalog(table)
        hit = cat.loc[cat["object_id"] == wildcards.object_id, column]
        return str(hit.iloc[0]) if len(hit) else ""

    return value


def per_object(checkpoints: Any, pattern: str) -> Callable[[Any], list[str]]:
    """An input function: `pattern` (with {object_id}) for every object of the catalogue."""

    def inputs(wildcards: Any) -> list[str]:
        return [fmt(pattern, object_id=oid) for oid in object_ids(checkpoints)]

    return inputs


def objects_targets(config: Mapping[str, Any], rules: Any) -> list[str]:
    """The catalogue, the decompositions, both galleries and the `objects` silhouette dataset."""
    return [
        rules.make_objects.output.table,
        rules.collect_decompositions.output.table,
        rules.gallery_objects.output.png,
        rules.gallery_decompositions.output.png,
        rules.object_silhouettes.output.table,
        rules.object_silhouettes.output.large,
        rules.object_silhouettes.output.sheet,
    ]


# ------------------------------------------------------------------ simulation (Sections 5.3, 5.4)
SIM_SPLITS = ("train", "test")

# The `sim` keys each script reads, through the pipeline.sim.stages function it calls.
SIM_KEYS = {
    # stages.sample_scenes: SceneRanges.from_config(scenes + views), the number of scenes; stages.settle_scenes:
    # Settle.from_config(settle) and physics_kwargs (the four solver keys: the rollouts' physics)
    "sample_scenes": (
        "scenes",
        "scenes_per_shard",
        "views_per_scene",
        "settle",
        "physics.timestep",
        "physics.impratio",
        "physics.noslip_iterations",
        "physics.iterations",
    ),
    # the script (camera.gl/backend, robot_view, figures, robot_camera) and stages.render_scene_views (camera,
    # NoiseModel.from_config(noise), physics_kwargs: the four solver keys; no hand is built)
    "render_views": (
        "camera",
        "noise",
        "physics.timestep",
        "physics.impratio",
        "physics.noslip_iterations",
        "physics.iterations",
        "robot_view",
        "robot_camera",
        "figures",
    ),
    # stages.generate_random
    "generate_grasps": ("random", "candidates_per_scene", "training_candidates_per_scene", "views_per_scene"),
    # stages.run_rollouts: Timing.from_config(executor) + executor.chunk, mcap, the executor's threads,
    # physics_kwargs and hand_settings (every physics key)
    "rollout": ("executor", "mcap", "threads", "physics"),
}


def sim_params(config: Mapping[str, Any], rule: str) -> dict[str, Any]:
    """The `sim` keys of SIM_KEYS[rule], passed as the rule's `sim` param."""
    return pick(config, "sim", SIM_KEYS[rule])


def sim_object_inputs(rules: Any) -> dict[str, str]:
    """The object set's files a scene needs: the catalogue and, as an 'every model.xml exists' token, the
    objects stage's aggregate decomposition table (docs/objects.md). Empty when the objects rules are absent."""
    if not (rules.has("make_objects") and rules.has("collect_decompositions")):
        return {}
    return {"catalog": rules.make_objects.output.table, "models": rules.collect_decompositions.output.table}


def object_model_inputs(rules: Any, checkpoints: Any) -> dict[str, Callable[[Any], list[str]]]:
    """Every object's MuJoCo model and convex parts, which the simulation stages read through the catalogue's
    paths: declared, so a job run away from a shared filesystem gets them (docs/scale.md). Empty without the
    objects rules."""
    if not sim_object_inputs(rules):
        return {}
    return {
        "model_files": per_object(checkpoints, rules.decompose_mesh.output.model),
        "convex_parts": per_object(checkpoints, rules.decompose_mesh.output.convex),
    }


def sim_shards(config: Mapping[str, Any]) -> list[tuple[str, int]]:
    """(split, shard) pairs of the active profile."""
    counts = get(config, "sim.shards")
    return [(split, i) for split in SIM_SPLITS for i in range(int(counts[split]))]


def sim_targets(config: Mapping[str, Any], rules: Any) -> list[str]:
    """Rollouts (+ MCAP) of every shard and the view pictures of shard 0 of each split."""
    out: list[str] = []
    for split, shard in sim_shards(config):
        wc = {"split": split, "shard": shard}
        out += [fmt(rules.rollout.output.table, **wc), fmt(rules.rollout.output.mcap, **wc)]
        if shard == 0:
            out += [fmt(rules.render_views.output.colourised, **wc), fmt(rules.render_views.output.cameras, **wc)]
    return out


# ------------------------------------------------------------------ the generative model GM (Sections 5.2, 5.5)
# The `grasping` keys each script reads; the `sim` keys the demonstrator shares with the rollouts and views.
GRASPING_KEYS = {
    # the script: DemoConfig.from_config(demonstrate), the demo views' depth backend
    "demonstrate": ("demonstrate", "demo_backend"),
    # GMParams.from_config(gm)
    "learn_generative": ("gm",),
}
GRASPING_SIM_KEYS = {
    # demonstration.demonstrate: physics_kwargs + HandSettings (physics), Timing (executor); demo_views.render_views:
    # Intrinsics (camera), NoiseModel (noise), the normal neighbours (camera)
    "demonstrate": ("physics", "executor", "camera", "noise"),
}


def grasping_params(config: Mapping[str, Any], rule: str) -> dict[str, Any]:
    """The `grasping` keys of GRASPING_KEYS[rule] (learn_generative: the `gm` mapping itself)."""
    if rule in ("learn_generative", "generate_grasps"):
        return dict(get(config, "grasping.gm"))
    return pick(config, "grasping", GRASPING_KEYS[rule])


def grasping_sim_params(config: Mapping[str, Any], rule: str) -> dict[str, Any]:
    """The `sim` keys of GRASPING_SIM_KEYS[rule]."""
    return pick(config, "sim", GRASPING_SIM_KEYS[rule])


def candidate_params(config: Mapping[str, Any]) -> dict[str, Any]:
    """generate_grasps' `gm` param: the GM parameters for the `gm` source, nothing for `random` (so a GM setting
    does not rerun random candidates)."""
    return grasping_params(config, "generate_grasps") if get(config, "sim.candidate_source") == "gm" else {}


def candidate_inputs(config: Mapping[str, Any], rules: Any) -> dict[str, str]:
    """generate_grasps' inputs: the shard's scenes and views, and for the `gm` source the learned models (their
    folder and summary table). Wildcards are filled by Snakemake (the patterns keep {split} and {shard})."""
    out = {"scenes": rules.sample_scenes.output.table, "views": rules.render_views.output.table}
    if get(config, "sim.candidate_source") == "gm":
        out["models"] = rules.learn_generative.output.models
        out["summary"] = rules.learn_generative.output.summary
    return out


def baseline_enabled(config: Mapping[str, Any]) -> bool:
    """The random baseline runs when asked for and the main source is not random already."""
    return bool(get(config, "grasping.baseline")) and get(config, "sim.candidate_source") != "random"


def evaluate_generative_inputs(config: Mapping[str, Any], rules: Any) -> dict[str, list[str]]:
    """Candidates and rollouts of every test shard: `<source>_candidates`, `<source>_rollouts` for the main source
    and, with the baseline, `random_candidates`, `random_rollouts`."""
    shards = [s for split, s in sim_shards(config) if split == "test"]
    pairs = [(get(config, "sim.candidate_source"), rules.generate_grasps, rules.rollout)]
    if baseline_enabled(config):
        pairs.append(("random", rules.generate_baseline, rules.rollout_baseline))
    out: dict[str, list[str]] = {}
    for name, gen, roll in pairs:
        out[f"{name}_candidates"] = [fmt(gen.output.table, split="test", shard=s) for s in shards]
        out[f"{name}_rollouts"] = [fmt(roll.output.table, split="test", shard=s) for s in shards]
    return out


def generative_targets(config: Mapping[str, Any], rules: Any) -> list[str]:
    """Demonstrations (tables, MCAP, Figure 5.3), the GM models and their summary, the baseline's rollouts and the
    Table 5.2 counterpart (GM runs only)."""
    out = [*rules.demonstrate.output, *rules.learn_generative.output]
    if get(config, "sim.candidate_source") == "gm":
        out += list(rules.evaluate_generative.output)
        if baseline_enabled(config):
            out += [
                fmt(f, split="test", shard=s)
                for split, s in sim_shards(config)
                if split == "test"
                for f in (rules.rollout_baseline.output.table, rules.rollout_baseline.output.mcap)
            ]
    return out


# ------------------------------------------------------------------ the evaluative networks (Sections 5.3, 5.5)
# build_dataset[split] -> pretrain_backbone[model] (init pretrain) -> train[model] -> predict[model, split] ->
# evaluate_simulation. The `evaluative` keys each script reads:
EVALUATIVE_KEYS = {
    # dataset.build_split: params image_size, val_fraction, balance
    "build_dataset": ("image_size", "val_fraction", "balance"),
    # training.pretrain_backbone(arch, width, image_size, ...) with TrainConfig(pretrain.*, threads), max_views
    "pretrain_backbone": ("width", "image_size", "threads", "pretrain"),
    # evaluative.ModelSpec(width, image_size, init) and training.TrainConfig
    "train": ("init", "width", "image_size", "epochs", "batch_size", "lr", "weight_decay", "patience", "threads"),
    # training.predict (the network's spec is in its file)
    "predict": ("threads",),
    # sim_evaluation.evaluate(threshold)
    "evaluate_simulation": ("threshold",),
}
EVALUATIVE_MODELS = ("em1", "em2")


def evaluative_params(config: Mapping[str, Any], rule: str) -> dict[str, Any]:
    """The `evaluative` keys of EVALUATIVE_KEYS[rule], passed as the rule's `evaluative` param."""
    return pick(config, "evaluative", EVALUATIVE_KEYS[rule])


def dataset_inputs(config: Mapping[str, Any], rules: Any, split: str) -> dict[str, Any]:
    """build_dataset's inputs: every shard's scenes, views, candidates and rollouts of the split, and the object
    catalogue (its `split` column: test scenes must use test objects only)."""
    shards = [s for sp, s in sim_shards(config) if sp == split]
    out: dict[str, Any] = {
        key: [fmt(rule.output.table, split=split, shard=s) for s in shards]
        for key, rule in (
            ("scenes", rules.sample_scenes),
            ("views", rules.render_views),
            ("candidates", rules.generate_grasps),
            ("rollouts", rules.rollout),
        )
    }
    objects = sim_object_inputs(rules)
    out["catalog"] = objects["catalog"] if objects else rules.sim_primitive_objects.output.catalog
    return out


def train_inputs(config: Mapping[str, Any], rules: Any, model: str) -> dict[str, str]:
    """train[model]'s inputs: the training split (grasps, views) and the backbone weights of the init: the
    pretraining's for `pretrain`, the user's file (evaluative.imagenet_weights.<model>) for `imagenet`."""
    out = {"grasps": fmt(rules.build_dataset.output.grasps, split="train"),
           "views": fmt(rules.build_dataset.output.views, split="train")}  # fmt: skip
    init = get(config, "evaluative.init")
    if init == "pretrain":
        out["backbone"] = fmt(rules.pretrain_backbone.output.weights, model=model)
    elif init == "imagenet":
        path = get(config, "evaluative.imagenet_weights").get(model, "")
        if not path:
            raise ValueError(
                f"evaluative.init is imagenet but evaluative.imagenet_weights.{model} is not set: supply a torchvision "
                "state dict file (nothing is downloaded), or use init pretrain / scratch"
            )
        out["backbone"] = path
    return out


def evaluative_models(config: Mapping[str, Any]) -> list[str]:
    """evaluative.models, in the order of EVALUATIVE_MODELS."""
    chosen = set(get(config, "evaluative.models"))
    return [m for m in EVALUATIVE_MODELS if m in chosen]


def evaluate_simulation_inputs(config: Mapping[str, Any], rules: Any) -> dict[str, Any]:
    """The test split's grasps, each model's predictions on it (`pred_<model>`) and, with the random baseline, its
    test rollouts and candidates."""
    out: dict[str, Any] = {"grasps": fmt(rules.build_dataset.output.grasps, split="test")}
    for m in evaluative_models(config):
        out[f"pred_{m}"] = fmt(rules.predict.output.table, model=m, split="test")
    if baseline_enabled(config):
        shards = [s for split, s in sim_shards(config) if split == "test"]
        out["random_rollouts"] = [fmt(rules.rollout_baseline.output.table, split="test", shard=s) for s in shards]
        out["random_candidates"] = [fmt(rules.generate_baseline.output.table, split="test", shard=s) for s in shards]
    return out


def evaluative_targets(config: Mapping[str, Any], rules: Any) -> list[str]:
    """Both dataset splits, every model's weights, log and learning curve, and the simulated evaluation."""
    out = [fmt(f, split=s) for s in SIM_SPLITS for f in rules.build_dataset.output]
    for m in evaluative_models(config):
        out += [fmt(f, model=m) for f in rules.train.output]
    return out + list(rules.evaluate_simulation.output)


# --- paired trial (Section 5.6, Table 5.5; docs/trial.md)
# The trial's evaluative methods need the networks' weights: gea1 / gea2 rank only when the evaluative rules
# (`train`, workflow/rules/evaluative.smk) are in the workflow, so the trial runs with gm and random without them.
TRIAL_NETWORKS = {"gea1": "em1", "gea2": "em2"}
# The `trial` keys the shard script reads (not `shards` or `methods`, which decide which jobs and inputs exist).
TRIAL_KEYS = (
    "objects",
    "scenes_per_shard",
    "candidates_per_scene",
    "backend",
    "mcap_rate_hz",
    "executor",
    "feasibility",
)
# The `sim` keys a trial shard uses: scenes and settling, the robot camera's view, the executor.
TRIAL_SIM_KEYS = ("scenes", "settle", "physics", "executor", "camera", "noise", "robot_camera", "random")


def trial_methods(config: Mapping[str, Any], rules: Any) -> list[str]:
    """`trial.methods` that can run: the networks' only when their training rule exists."""
    return [m for m in get(config, "trial.methods") if m not in TRIAL_NETWORKS or rules.has("train")]


def trial_params(config: Mapping[str, Any]) -> dict[str, Any]:
    return pick(config, "trial", TRIAL_KEYS)


def trial_sim_params(config: Mapping[str, Any]) -> dict[str, Any]:
    return pick(config, "sim", TRIAL_SIM_KEYS)


def trial_inputs(config: Mapping[str, Any], rules: Any) -> dict[str, Any]:
    """A trial shard's inputs: the object set, the GM models, and the weights of each configured network (the
    objects' model files come beside them: `object_model_inputs`)."""
    out: dict[str, Any] = dict(sim_object_inputs(rules))
    if not out and rules.has("sim_primitive_objects"):
        out["catalog"] = rules.sim_primitive_objects.output.catalog
    out["gm_models"] = rules.learn_generative.output.models
    out["gm_summary"] = rules.learn_generative.output.summary
    for method in trial_methods(config, rules):
        if method in TRIAL_NETWORKS:
            out[method] = fmt(rules.train.output.weights, model=TRIAL_NETWORKS[method])
    return out


def trial_shard_files(config: Mapping[str, Any], rules: Any, key: str) -> list[str]:
    return [fmt(getattr(rules.paired_trial.output, key), shard=s) for s in range(int(get(config, "trial.shards")))]


def trial_collect_inputs(config: Mapping[str, Any], rules: Any) -> dict[str, list[str]]:
    return {k: trial_shard_files(config, rules, k) for k in ("outcomes", "views", "candidates")}


def trial_targets(config: Mapping[str, Any], rules: Any) -> list[str]:
    """The paired outcomes, the McNemar tables, the Figure 5.14 counterpart and every shard's MCAP."""
    return [*rules.collect_trial.output, *trial_shard_files(config, rules, "mcap")]


# ------------------------------------------------------------------ resources (docs/scale.md, section 4)
# CPU seconds per unit measured in the default run (benchmarks/results, loaded 2-core machine; docs/scale.md):
# the rates scripts/cost_thesis.py reports, used to size a job's `runtime` for the active profile.
SIM_CPU_S = {"sample_scenes": 1 / 26.7, "render_views": 1 / 29.7, "rollout": 1 / 11.8}
RUNTIME_MARGIN = 3  # a cluster's time limit: three times the projected CPU time, at least 5 min


def mem_mb(peak_mb: float, per_input_mb: float = 0.0) -> Callable[..., int]:
    """A rule's `mem_mb`: twice the peak RSS its benchmark measured in the default run (at least 1 GB) plus
    `per_input_mb` MB per MB of input (stages whose tables grow with the profile), rounded up to 500 MB, times the
    attempt, so a job retried by a cluster profile asks for more."""

    def mem(wildcards: Any, input: Any, attempt: int) -> int:
        need = 2 * peak_mb + per_input_mb * float(input.size_mb)
        return max(1000, int(-(-need // 500) * 500)) * attempt

    return mem


def sim_runtime(config: Mapping[str, Any], rule: str) -> int:
    """Minutes a shard of `rule` may run under `config`: its units (scenes, views, rollouts; GM generation by the
    cost model of pipeline.reporting.scale) at the measured rates, on the rule's threads, with RUNTIME_MARGIN."""
    from pipeline.reporting.scale import gm_cpu_s

    sim = get(config, "sim")
    scenes, threads = sim["scenes_per_shard"], 1
    if rule in ("generate_grasps", "paired_trial"):
        scenes = get(config, "trial.scenes_per_shard") if rule == "paired_trial" else scenes
        cpu = scenes * 2 * gm_cpu_s(config)  # x2: surface features and the load the rates were measured under
        threads = get(config, "trial.threads") if rule == "paired_trial" else 1
    elif rule == "render_views":
        cpu = scenes * sim["views_per_scene"] * SIM_CPU_S[rule]
    elif rule in ("rollout", "rollout_baseline"):
        per_scene = max(sim["candidates_per_scene"], sim["training_candidates_per_scene"])
        cpu, threads = scenes * per_scene * SIM_CPU_S["rollout"], sim["threads"]
    else:
        cpu = scenes * SIM_CPU_S[rule]
    return max(5, int(-(-RUNTIME_MARGIN * cpu / max(1, threads) // 60)))
