"""Part II's 3D object set (thesis Section 5.4, Table 5.1, Figures 5.7 and 5.10), procedural because the thesis's
294 models are not public.

- `classes`: the 20 classes, Table 5.1's weight ranges, the placement rule of each class;
- `primitives`: geometry the recipes share (solids of revolution, vessels, tubes, hulls, booleans, handles);
- `recipes`: the 20 class recipes and `generate` (one object from a class, a variant and a seed);
- `utensils`: the recipes of the five utensils (fork, spoon, spatula, knife, scissors), standing handle down;
- `meshes`: the object frame, the checks every mesh passes, mesh files;
- `external`: a user's own meshes, repaired or rejected with a reason;
- `objectset`: ids, train/test split and seeds (`plan`), the catalogue `objects.parquet` (`make_objects`);
- `decompose`: CoACD convex parts and the standalone MuJoCo model of each object (Figure 5.10);
- `silhouettes`: the `objects` shape dataset of Part I (Sections 3.4.3-3.4.4);
- `gallery`: the pictures of Figures 5.7 and 5.10.
- `config_problems`: this part's cross-key checks of the config (gathered by `pipeline.config`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from pipeline.core.config import section


def config_problems(config: Mapping[str, Any]) -> list[str]:
    """A positive test fraction must hold out at least one object. (That every class keeps a training object
    holds by construction: `pipeline.objects.objectset.test_counts` keeps one per class, tested there.) The rule
    is test_counts' own, inlined so that parsing the Snakefile does not import trimesh."""
    counts, frac = section(config, "objects.counts"), section(config, "objects.test_fraction")
    if not isinstance(counts, Mapping) or not frac:
        return []
    total = sum(counts.values())
    if not total:
        return []
    if not any(n >= 2 for n in counts.values()):
        return [
            f"objects.test_fraction: {frac} holds out no object: no class of objects.counts has the 2 objects it "
            "needs (one stays in training); raise a count to 2 or set the fraction to 0"
        ]
    if round(total * frac) == 0:
        return [f"objects.test_fraction: {frac} of {total} objects rounds to no test object; raise it or set it to 0"]
    return []
