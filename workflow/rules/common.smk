# Shared by every rule file: config validation (before any job runs), paths and helpers.
import sys
from pathlib import Path

sys.path.insert(0, workflow.basedir)  # `pipeline` importable without installing it

from pipeline.config import ConfigError, get, validate_config

try:
    validate_config(config)
except ConfigError as err:
    raise WorkflowError(str(err)) from None

RESULTS = "results"
LOGS = "logs"
BENCH = "benchmarks/results"
# Vendored data: a relative path is relative to the repository, so `-d elsewhere` still finds it.
RESOURCES = str(Path(workflow.basedir) / config["resources_dir"])

# Built-in shape datasets come from pipeline.shapes; `objects` from the object set; the rest are custom.
BUILTIN_DATASETS = ["animals", "mnist", "mnist_rot", "mnist_rbi", "convex"]
DATASETS = list(config["shapes"]["datasets"])


def cfg(dotted):
    """One config value by dotted key, for `params:` (the config is validated, so it exists)."""
    return get(config, dotted)
