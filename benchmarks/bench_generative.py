"""GM generation time for one reference cloud (goal: 1,000 ranked candidates in at most 20 s on this
2-core machine; the thesis: 1,000 in 20 s on 16 cores; the notes' prototype: 140 s on one core), split by phase.

The 70 models (10 grasps x 7 views, 5.2.5) are learned here from scripted demonstrations on primitives (a side power
grasp of a can and a top pinch of a small box, alternating over the 10 grasp-type indices), each from its own 7
noisy views; the reference cloud is one noisy view of a 10 % larger can.  Setup (simulation, rendering, learning) is
not timed.

    .venv/bin/python benchmarks/bench_generative.py [--seeds 100000] [--steps 30 470] [--views 7] [--grasps 10]
                                                    [--query-kernels 5000] [--repeats 1] [--cache DIR]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402

from pipeline.grasping.generative import generation as GN  # noqa: E402
from pipeline.grasping.generative import model as G  # noqa: E402
from pipeline.sim import candidates as K  # noqa: E402
from pipeline.sim import rollout as R  # noqa: E402
from tests.helpers import gm as GMH  # noqa: E402

CAN = (0.033, 0.06)
BOX = (0.015, 0.02, 0.04)


def views(n: int, rng: np.random.Generator) -> list[np.ndarray]:
    """n camera positions around the +x side, 0.6-0.8 m away, 30-55 degrees up."""
    out = []
    for _ in range(n):
        az, el, d = rng.uniform(-1.2, 1.2), np.deg2rad(rng.uniform(30, 55)), rng.uniform(0.6, 0.8)
        out.append(np.array([d * np.cos(el) * np.cos(az), d * np.cos(el) * np.sin(az), d * np.sin(el)]))
    return out


def build_models(n_grasps: int, n_views: int, seed: int = 0) -> list[G.GraspModel]:
    rng = np.random.default_rng(seed)
    demos = []
    with R.Executor(nthread=2) as ex:
        w, c = K.side_power_grasp((0.0, 0.0), CAN[0], 0.095)
        d, ok = GMH.record_demonstration(GMH.primitive_scene("can", CAN), w, c, ex, "power_wrap")
        demos.append(("can", CAN, d, ok))
        w, c = K.top_pinch_grasp((0.0, 0.0, 0.06))
        d, ok = GMH.record_demonstration(GMH.primitive_scene("box", BOX, mass=0.05, friction=1.0), w, c, ex, "pinch")
        demos.append(("box", BOX, d, ok))
    print("demonstrations: " + ", ".join(f"{k} {'lifted' if ok else 'FAILED'}" for k, _, _, ok in demos))
    models = []
    for g in range(n_grasps):
        kind, size, d, _ = demos[g % len(demos)]
        d = G.Demonstration(**{**d.__dict__, "grasp_type": G.GRASP_TYPES[g], "grasp_type_index": g})
        scene = GMH.primitive_scene(kind, size, with_hand=False)
        for v, eye in enumerate(views(n_views, rng)):
            target = (0.0, 0.0, 0.05 if kind == "can" else 0.04)
            cloud = GMH.view_cloud(scene, eye, target, rng=np.random.default_rng(rng.integers(1 << 31)))
            models.append(G.learn_model(d, cloud, view=v, model_id=f"{G.GRASP_TYPES[g]}-v{v}"))
    return models


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p0 = G.GMParams()
    ap.add_argument("--seeds", type=int, default=p0.n_seeds)
    ap.add_argument("--steps", type=int, nargs=2, default=list(p0.anneal_steps))
    ap.add_argument("--query-kernels", type=int, default=p0.query_kernels)
    ap.add_argument("--grasps", type=int, default=10)
    ap.add_argument("--views", type=int, default=7)
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--select", type=int, default=100)
    ap.add_argument("--threads", type=int, default=2, help="objective threads (this machine has 2 cores)")
    ap.add_argument("--cache", type=Path, default=None, help="folder to keep the learned models in (npz)")
    args = ap.parse_args()
    t = time.perf_counter()
    cached = sorted(args.cache.glob("model-*.npz")) if args.cache else []
    if len(cached) == args.grasps * args.views:
        models = [G.load_model(f) for f in cached]
    else:
        models = build_models(args.grasps, args.views)
        if args.cache:
            for i, m in enumerate(models):
                G.save_model(m, args.cache / f"model-{i:03d}.npz")
    links = sum(len(m.contacts) for m in models)
    print(
        f"{len(models)} models, {links} contact models ({links / len(models):.1f} links per model), setup {time.perf_counter() - t:.0f} s"
    )
    cloud = GMH.view_cloud(GMH.primitive_scene("can", (CAN[0] * 1.1, CAN[1] * 1.1), with_hand=False), (0.45, -0.35, 0.5),
                         rng=np.random.default_rng(5))  # fmt: skip
    print(f"reference cloud: {len(cloud)} points")
    params = G.GMParams(
        n_seeds=args.seeds, anneal_steps=tuple(args.steps), query_kernels=args.query_kernels, threads=args.threads
    )
    load = os.getloadavg()
    for r in range(args.repeats):
        cpu = time.process_time()
        g = GN.generate(models, cloud, np.random.default_rng(r), params, n_select=args.select)
        cpu = time.process_time() - cpu
        tm = g.timings
        print(
            f"\nrun {r}: {len(g)} ranked candidates in {tm['total']:.1f} s wall, {cpu:.1f} s CPU (process, all threads), "
            f"{args.threads} thread(s), load average before: {load[0]:.1f}"
        )
        print("  phases (wall; inside the objective summed over its threads):")
        phases = [
            ("query density build (Eq. 5.7)", tm.get("query_density", 0)),
            ("collision field", tm.get("collision_field", 0)),
            ("seeding (draws, FK of the seeded link)", tm.get("seeding", 0)),
            ("seed evaluation: density", tm.get("seed_density", 0)),
            ("seed evaluation: collision", tm.get("seed_collision", 0)),
            ("seed evaluation: FK", tm.get("seed_fk", 0)),
            ("seed evaluation: configuration", tm.get("seed_config", 0)),
            ("annealing: density", tm.get("anneal_density", 0)),
            ("annealing: collision", tm.get("anneal_collision", 0)),
            ("annealing: FK", tm.get("anneal_fk", 0)),
            ("annealing: configuration", tm.get("anneal_config", 0)),
            ("annealing: moves + Metropolis", tm.get("anneal_anneal_moves", 0)),
            ("selection + waypoints", tm.get("selection", 0)),
        ]
        for name, v in phases:
            print(f"  {name:42s} {v:6.2f} s  {100 * v / tm['total']:5.1f} %")
        by_stage = {s: int((g.selection_stage == s).sum()) for s in ("global", "type")}
        print(
            f"  selected {by_stage}, types among them: {np.bincount(g.grasp_type_index[g.selection_stage != ''], minlength=10)}"
        )
        print(f"  top log-likelihoods: {np.round(g.log_likelihood[:5], 2)}")
    print(f"load average after: {os.getloadavg()[0]:.1f} (2 cores; other engineers' jobs share them)")


if __name__ == "__main__":
    main()
