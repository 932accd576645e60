"""evaluative.smk, the evaluative networks EM1 and EM2 (Sections 5.3, 5.5): the `evaluative` keys each stage
reads, the grasp dataset's and the training's inputs, the simulated evaluation's."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from pipeline.core.config import get

from .common import fmt, pick
from .generative import baseline_enabled
from .sim import SIM_SPLITS, sim_object_inputs, sim_shards

__all__ = [
    "EVALUATIVE_KEYS",
    "EVALUATIVE_MODELS",
    "evaluative_params",
    "network_seeds",
    "network_seed",
    "standardise_for",
    "train_params",
    "dataset_inputs",
    "train_inputs",
    "evaluative_models",
    "evaluate_simulation_inputs",
    "ranking_diagnostics_inputs",
    "evaluative_targets",
]


# build_dataset[split] -> pretrain_backbone[model] (init pretrain) -> train[model] -> predict[model, split] ->
# evaluate_simulation. The `evaluative` keys each script reads:
EVALUATIVE_KEYS = {
    # dataset.build_split: params image_size, val_fraction, balance, score_view, crop (with the render's camera
    # crop and depth range: `evaluative_params`)
    # and patch (EM-L's, with the render's camera crop)
    "build_dataset": ("image_size", "val_fraction", "balance", "score_view", "crop", "patch", "train_views"),
    # pretraining.pretrain_backbone(arch, width, image_size, ...) with TrainConfig(pretrain.*, threads), max_views
    "pretrain_backbone": ("width", "image_size", "threads", "pretrain"),
    # evaluative.ModelSpec(width, image_size, init) and training.TrainConfig
    "train": (
        "init",
        "width",
        "image_size",
        "epochs",
        "batch_size",
        "lr",
        "weight_decay",
        "patience",
        "select_on",
        "threads",
        "standardise_grasp",
    ),
    # training.predict (the network's spec is in its file)
    "predict": ("threads",),
    # evaluation.simulated.evaluate(threshold)
    "evaluate_simulation": ("threshold", "balance"),
}
EVALUATIVE_MODELS = ("em1", "em2", "eml")  # eml: EM-L, the grasp-centred network (beyond the thesis)


def evaluative_params(config: Mapping[str, Any], rule: str) -> dict[str, Any]:
    """The `evaluative` keys of EVALUATIVE_KEYS[rule], passed as the rule's `evaluative` param; build_dataset's
    `crop` also carries the render's crop and depth range (sim.camera), which the object crop reads."""
    out = pick(config, "evaluative", EVALUATIVE_KEYS[rule])
    if "crop" in out:
        cam = {"render_crop": get(config, "sim.camera.crop"), "depth_range": get(config, "sim.camera.depth_range")}
        out["crop"] = {**out["crop"], **cam}
    if "patch" in out:  # EM-L's alone: without eml, no patches built, so editing them reruns nothing
        eml = "eml" in get(config, "evaluative.models")
        out["patch"] = {**out["patch"], "render_crop": get(config, "sim.camera.crop")} if eml else None
    return out


def network_seeds(config: Mapping[str, Any]) -> list[int]:
    """evaluative.seeds: the first is the main run (models/{model}.pt, predictions/{model}/), the rest train_seed's
    and predict_seed's (models/seeds/{seed}/, predictions/seeds/{seed}/), for the spread over seeds."""
    return [int(s) for s in get(config, "evaluative.seeds")]


def network_seed(config: Mapping[str, Any], wildcards: Any) -> int:
    """The training seed of a train / train_seed job: its `seed` wildcard, or the first seed (the main run)."""
    seed = getattr(wildcards, "seed", None)
    return network_seeds(config)[0] if seed is None else int(seed)


def standardise_for(config: Mapping[str, Any], model: str) -> bool:
    """evaluative.standardise_grasp for one network: a bool is both networks', a mapping each one's (left out:
    false, the schema's default)."""
    value = get(config, "evaluative.standardise_grasp")
    return bool(value.get(model, False)) if isinstance(value, Mapping) else bool(value)


def train_params(config: Mapping[str, Any], model: str) -> dict[str, Any]:
    """train[model]'s `evaluative` param: EVALUATIVE_KEYS["train"] with standardise_grasp resolved for this network
    (so a change to the other network's setting does not rerun this one); EM-L trains from random weights on its
    patches, so its init is `scratch` and its input side the patch's."""
    out = evaluative_params(config, "train") | {"standardise_grasp": standardise_for(config, model)}
    if model == "eml":
        out |= {"init": "scratch", "image_size": int(get(config, "evaluative.patch.size"))}
    return out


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
    # Ancient: a change to the split's objects reaches the dataset through its scenes, views and rollouts (their
    # stages rerun on the split's catalogue digest). No digest param here: its inputs do not wait for the
    # make_objects checkpoint, so Snakemake would plan it with the digest unknown and rerun what follows it.
    if objects:
        from snakemake.io import ancient

        out["catalog"] = ancient(objects["catalog"])
    else:
        out["catalog"] = rules.sim_primitive_objects.output.catalog
    return out


def train_inputs(config: Mapping[str, Any], rules: Any, model: str) -> dict[str, str]:
    """train[model]'s inputs: the training split (grasps, views) and the backbone weights of the init: the
    pretraining's for `pretrain`, the user's file (evaluative.imagenet_weights.<model>) for `imagenet`."""
    out = {"grasps": fmt(rules.build_dataset.output.grasps, split="train"),
           "views": fmt(rules.build_dataset.output.views, split="train")}  # fmt: skip
    init = get(config, "evaluative.init") if model != "eml" else "scratch"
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
    """The test split's grasps, each model's predictions on it (`pred_<model>`), the training split's grasps and
    every seed's validation predictions (`val_<model>`: the first seed's; they fix the accuracy thresholds beside
    0.5) and, with the random baseline, its test rollouts and candidates."""
    out: dict[str, Any] = {"grasps": fmt(rules.build_dataset.output.grasps, split="test")}
    for m in evaluative_models(config):
        out[f"pred_{m}"] = fmt(rules.predict.output.table, model=m, split="test")
        out[f"val_{m}"] = fmt(rules.train.output.val_predictions, model=m)
    out |= seed_inputs(config, rules, "test") | seed_inputs(config, rules, "val")
    out["train"] = fmt(rules.build_dataset.output.grasps, split="train")
    if baseline_enabled(config):
        shards = [s for split, s in sim_shards(config) if split == "test"]
        out["random_rollouts"] = [fmt(rules.rollout_baseline.output.table, split="test", shard=s) for s in shards]
        out["random_candidates"] = [fmt(rules.generate_baseline.output.table, split="test", shard=s) for s in shards]
    return out


def seed_inputs(config: Mapping[str, Any], rules: Any, split: str) -> dict[str, str]:
    """The other seeds' predictions on a split (`seed<k>_<split>_<model>`): predict_seed's on test, train_seed's
    on the validation scenes."""
    out = {}
    for k in network_seeds(config)[1:]:
        for m in evaluative_models(config):
            path = (fmt(rules.train_seed.output.val_predictions, model=m, seed=k) if split == "val"
                    else fmt(rules.predict_seed.output.table, model=m, split=split, seed=k))  # fmt: skip
            out[f"seed{k}_{split}_{m}"] = path
    return out


def ranking_diagnostics_inputs(config: Mapping[str, Any], rules: Any) -> dict[str, Any]:
    """evaluate_simulation's test grasps and predictions of every seed (not the random source: the diagnostics draw
    their own random order), the training split's grasps (the grasp-type regression is fitted on them; its `val`
    part are the validation scenes) and every seed's validation predictions (`val_<model>`: the first seed's)."""
    out = {k: v for k, v in evaluate_simulation_inputs(config, rules).items() if not k.startswith("random_")}
    out |= {f"val_{m}": fmt(rules.train.output.val_predictions, model=m) for m in evaluative_models(config)}
    return out | seed_inputs(config, rules, "val") | {"train": fmt(rules.build_dataset.output.grasps, split="train")}


def evaluative_targets(config: Mapping[str, Any], rules: Any) -> list[str]:
    """Both dataset splits, every model's weights, log and learning curve (of every seed), the simulated evaluation
    and its ranking diagnostics."""
    out = [fmt(f, split=s) for s in SIM_SPLITS for f in rules.build_dataset.output]
    for m in evaluative_models(config):
        out += [fmt(f, model=m) for f in rules.train.output]
        out += [fmt(f, model=m, seed=k) for k in network_seeds(config)[1:] for f in rules.train_seed.output]
    return out + list(rules.evaluate_simulation.output) + list(rules.ranking_diagnostics.output)
