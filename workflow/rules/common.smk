# Shared by every rule file: config validation (before any job runs), paths, the software env.
# Helper functions live in pipeline/dag.py so rule files hold only rules (snakemake --lint).
import sys
from functools import partial
from pathlib import Path

sys.path.insert(0, workflow.basedir)  # `pipeline` importable without installing it

from pipeline import dag
from pipeline.core.config import ConfigError, get, validate_config

try:
    validate_config(config)
except ConfigError as err:
    raise WorkflowError(str(err)) from None

RESULTS = "results"
LOGS = "logs"
BENCH = "benchmarks/results"
ENV = "../envs/pipeline.yaml"  # relative to the rule files
# Vendored data: a relative path is relative to the repository, so `-d elsewhere` still finds it.
RESOURCES = str(Path(workflow.basedir) / config["resources_dir"])
BUILTIN_DATASETS = ["animals", "mnist", "mnist_rot", "mnist_rbi", "convex"]
DATASETS = list(config["shapes"]["datasets"])

# What `all` builds, by stage family: each rule file adds its own entry after its rules.
TARGETS = {}

# cfg("chop.rad"): one validated config value, for `params:`
cfg = partial(get, config)
