"""Benchmark: CoACD convex decomposition seconds per object, by class, and the total for the default set.

    .venv/bin/python benchmarks/bench_decompose.py [--per-class 2] [--profile default|thesis|smoke] [--coacd-defaults]

Decomposes `--per-class` objects of every class present in the profile (at the profile's CoACD settings, or
CoACD's own defaults), prints a table of seconds and parts by class and projects the total for the profile's whole
set: sum over classes of (mean seconds x objects of that class), as wall time and as CPU time of the CoACD process
(the CPU time does not depend on what else loads the machine; a job per object, so on n idle cores the wall time is
about the CPU total / n). Reference measured before the project
started, at CoACD's default threshold: ~0.6 s for a bottle, 6-8 s for a mug. Note the load average printed: the
machine is shared, so seconds inflate with contention.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


def profile_config(name: str) -> dict:
    import yaml
    from snakemake.utils import update_config

    from pipeline.config import validate_config

    config = yaml.safe_load(open(ROOT / "config.yaml"))
    if name != "default":
        update_config(config, yaml.safe_load(open(ROOT / "profiles" / f"{name}.yaml")))
    return validate_config(config)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--profile", default="default", choices=["default", "smoke", "thesis"])
    ap.add_argument("--per-class", type=int, default=2, help="objects decomposed per class")
    ap.add_argument("--classes", nargs="*", default=None, help="only these classes")
    ap.add_argument("--coacd-defaults", action="store_true", help="CoACD's own defaults instead of the profile's")
    args = ap.parse_args()

    import pandas as pd

    from pipeline.objects.classes import CLASSES
    from pipeline.objects.decompose import COACD_DEFAULTS, convex_decomposition
    from pipeline.objects.objectset import plan
    from pipeline.objects.recipes import generate

    config = profile_config(args.profile)
    o = config["objects"]
    params = dict(COACD_DEFAULTS) if args.coacd_defaults else o["coacd"]
    specs = plan(o["counts"], o["test_fraction"], config["seed"])
    counts = pd.Series([s.class_name for s in specs]).value_counts()
    classes = [c for c in CLASSES if c in counts and (not args.classes or c in args.classes)]
    print(f"profile {args.profile}: {len(specs)} objects; CoACD {params}")
    print(f"load average at start: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    rows = []
    for c in classes:
        for s in [s for s in specs if s.class_name == c][: args.per_class]:
            mesh, variant = generate(c, s.index, s.seed, o["max_extent"])
            dec = convex_decomposition(mesh, params)
            rows.append({"class": c, "object": s.object_id, "variant": variant, "faces": len(mesh.faces),
                         "seconds": dec.seconds, "cpu_s": dec.cpu_seconds, "parts": len(dec.parts)})  # fmt: skip
            print(f"  {s.object_id:12s} {variant:14s} {len(mesh.faces):6d} faces  {dec.seconds:7.2f} s wall"
                  f"  {dec.cpu_seconds:7.2f} s cpu  {len(dec.parts):3d} parts", flush=True)  # fmt: skip
    df = pd.DataFrame(rows)
    by = df.groupby("class").agg(seconds=("seconds", "mean"), cpu_s=("cpu_s", "mean"), parts=("parts", "mean"),
                                 n=("seconds", "size"))  # fmt: skip
    by["objects_in_set"] = counts.reindex(by.index)
    by["projected_s"] = by.seconds * by.objects_in_set
    by["projected_cpu_s"] = by.cpu_s * by.objects_in_set
    print(by.round(2).to_string())
    total = float(by.projected_s.sum())
    cpu_total = float(by.projected_cpu_s.sum())
    print(f"load average at end: {os.getloadavg()[0]:.2f}")
    print(f"projected decomposition total for the {args.profile} set ({int(counts[classes].sum())} objects): "
          f"{total:.0f} s wall one after another (~{total / 120:.1f} min on 2 cores at this load); "
          f"{cpu_total:.0f} CPU-seconds (~{cpu_total / 120:.1f} min on 2 idle cores)")  # fmt: skip


if __name__ == "__main__":
    t0 = time.time()
    main()
    print(f"benchmark wall time {time.time() - t0:.0f} s")
