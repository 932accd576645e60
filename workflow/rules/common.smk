# Shared by every rule file: config validation (before any job runs), paths, the software env, wildcard constraints.
# The functions the rules call (input functions, targets, config slices for `params:`) live in the plain package
# workflow/rules/dag/ (one module per rule file), imported below as `dag`: `snakemake --lint` objects only to a file
# that mixes rules and functions, and `pipeline/` holds the science, which never imports Snakemake.
import sys
from functools import partial
from pathlib import Path

sys.path.insert(0, workflow.basedir)  # `pipeline` importable without installing it
sys.path.insert(0, str(Path(workflow.basedir) / "workflow" / "rules"))  # dag/

import dag
from pipeline.config import validate_config
from pipeline.core.config import ConfigError, get
from snakemake.scheduling.job_scheduler import JobScheduler

# Snakemake's idle re-checks of the job selection, one chain instead of one per finished job (docs/architecture.md 4.1).
dag.single_reevaluation(JobScheduler)

# With a default storage provider rule outputs are storage-flagged: dag.plain strips the flag (it reads dag/common.py).
if workflow.storage_settings.default_storage_provider:
    dag.common.STORAGE_PREFIX = workflow.storage_settings.default_storage_prefix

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


# Every wildcard of every rule file, once. A rule may narrow one further (prepare_shapes leaves `objects` to the
# object stages).
wildcard_constraints:
    dataset=r"[a-z][a-z0-9_]*",  # the schema's pattern for shapes.datasets
    layer=r"[1-9][0-9]*",
    experiment="classes|objects|views",  # the schema's chop_eval.growth.experiments
    object_id=r"[a-z][a-z0-9_]*",
    split="train|test",
    shard=r"\d+",


# What `all` builds, by stage family: each rule file adds its own entry after its rules,
# TARGETS["<family>"] = dag.<family>_targets(config, rules).
TARGETS = {}

# The grasping chain's single-job steps (demonstrate, learn_generative, build_dataset): every later Part II stage
# waits on them, so they start before any other ready job (Snakemake schedules a higher `priority:` first).
CRITICAL_PATH = 10

# cfg("chop.rad"): one validated config value, for `params:`
cfg = partial(get, config)
