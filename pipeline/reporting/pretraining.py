"""The report's check of Section 6.3's hypothesis: a CNN pre-trained from a compositional hierarchy (here started
from CHOP's layer-1 filters and layer-2 parts, `pipeline.experiments.hybrid`) converges faster than from a random
start."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pipeline.reporting.finding import Finding, read_optional

CLAIM = "a CHOP-initialised CNN reaches the validation target in fewer epochs than a random start (6.3, hypothesis)"


def check_hybrid(results: Path) -> list[Finding]:
    """Per dataset: mean epochs to the target accuracy, CHOP start vs random start, and the test accuracies."""
    t = read_optional(results, "chop/hybrid/summary.parquet")
    if t is None:
        return [Finding("6.3", CLAIM, "hypothesised, not measured", "-", "absent")]
    out = []
    for ds, sub in t.groupby("dataset", sort=False):
        s = sub.set_index("init")
        if not {"chop", "random"} <= set(s.index):
            continue
        c, r = s.loc["chop"], s.loc["random"]
        # a start that never reached the target counts as slower than one that did
        ec = c.epochs_to_target_mean if c.reached else np.inf
        er = r.epochs_to_target_mean if r.reached else np.inf
        verdict = "reproduced" if ec < er else "not reproduced"
        # the means are over the seeds that reached the target: they compare only when every seed of both did, or
        # when one start reached it on every seed and the other on none; a budget too short for the target (the
        # smoke profile) decides nothing
        all_c, all_r, none_c, none_r = c.reached == c.seeds, r.reached == r.seeds, c.reached == 0, r.reached == 0
        if not ((all_c and all_r) or (all_c and none_r) or (none_c and all_r)):
            verdict = "inconclusive"
        out.append(Finding("6.3", f"{CLAIM}: {ds}", "hypothesised, not measured",
                           f"{ec:.1f} vs {er:.1f} epochs to {100 * c.target:.0f} % (reached {c.reached}/{c.seeds}, "
                           f"{r.reached}/{r.seeds}); test {100 * c.test_accuracy_mean:.1f} vs "
                           f"{100 * r.test_accuracy_mean:.1f} %", verdict, "means over the seeds"))  # fmt: skip
    return out
