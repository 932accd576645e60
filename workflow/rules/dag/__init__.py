"""What the rule files compute while Snakemake builds the DAG: input functions, the targets of `all`, and the slice
of the config that each rule passes in `params:`.

This is workflow code, not science: it knows rule names, checkpoints and the config's layout, so it lives beside the
rules rather than in `pipeline/` (which never imports Snakemake). It is a plain package, not `.smk` files, because
`snakemake --lint` objects to a file that mixes rules and functions; `common.smk` puts workflow/rules on `sys.path`
and imports it as `dag`. One module per rule file, in the order the Snakefile includes them, each named after it:

    common      plain / fmt / expand (rule outputs' patterns), pick (config slices): every family uses them
    shapes      shapes.smk       Part I datasets
    chop        chop.smk         CHOP learning (3.1-3.3), the mine_layer checkpoint walk
    chop_eval   chop_eval.smk    inference, retrieval, classification, growth, OR ablation (3.2.2, 3.4, 3.5)
    objects     objects.smk      the object set (5.4), the make_objects checkpoint's per-object jobs
    sim         sim.smk          scenes, views, rollouts (5.3, 5.4)
    generative  generative.smk   demonstrations, GM, candidate generation, the random baseline (5.2, 5.5)
    evaluative  evaluative.smk   EM1 / EM2 (5.3, 5.5)
    trial       trial.smk        the paired trial (5.6)
    resources   mem_mb and runtime of every family's jobs (docs/scale.md)
    scheduling  one pending re-evaluation of Snakemake's job selection (docs/architecture.md 4.1)

Rule files call every function as `dag.<name>` (each module's `__all__`, gathered here). The modules import nothing
heavy at import time (no pandas, pyarrow, torch, mujoco, trimesh): Snakemake imports this package at every start,
dry runs and cluster jobs included; the few functions that read a table import what they need when called.

Conventions:
- every stage family has `<family>_targets(config, rules) -> list[str]`, called at the end of its rule file as
  `TARGETS["<family>"] = dag.<family>_targets(config, rules)`;
- paths come from `rules.<name>.output.<key>` (wildcards filled with `fmt` or `expand`, which take storage-flagged
  outputs too), never from strings repeated here;
- `params:` get only the config keys their script reads (see `pick`): Snakemake reruns a job when its params change,
  so a whole section would rerun it whenever any key of that section changed.
"""

from .chop import *  # noqa: F403
from .chop_eval import *  # noqa: F403
from .common import *  # noqa: F403
from .evaluative import *  # noqa: F403
from .generative import *  # noqa: F403
from .objects import *  # noqa: F403
from .resources import *  # noqa: F403
from .scheduling import *  # noqa: F403
from .shapes import *  # noqa: F403
from .sim import *  # noqa: F403
from .trial import *  # noqa: F403
