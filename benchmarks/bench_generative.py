"""GM generation time for one reference cloud (goal: 1,000 ranked candidates in at most 20 s on this
2-core machine; the thesis: 1,000 in 20 s on 16 cores; the notes' prototype: 140 s on one core), split by phase,
against a baseline revision of the code timed in the same run on the same models and cloud.

Two settings: the notes' (100,000 seeds, 5,000 query kernels, 30 + 470 annealing steps, `--threads` threads): wall
seconds per 1,000 ranked candidates; the DAG's defaults (config.yaml grasping.gm: 30,000 seeds, 500 query kernels,
10 + 90 steps, one thread): CPU seconds per scene (one generation).  The baseline (`--baseline-rev`, default the
commit before the compiled kernels) is `git archive`d into a temporary folder and run in a subprocess; each
timing runs in its own subprocess, old and new alternating, so both see the same machine load; each prints the
median over `--repeats` and the ratio per repeat.  Each worker first runs one small untimed generation (the compiled
kernels' cache load, once per job in the DAG).

The 70 models (10 grasps x 7 views, 5.2.5) are learned here from scripted demonstrations on primitives (a side power
grasp of a can and a top pinch of a small box, alternating over the 10 grasp-type indices), each from its own 7
noisy views; the reference cloud is one noisy view of a 10 % larger can.  Setup (simulation, rendering, learning) is
not timed.

    .venv/bin/python benchmarks/bench_generative.py [--baseline-rev b352b42 | --no-baseline] [--repeats 1]
                                [--settings notes default] [--views 7] [--grasps 10] [--cache DIR] [--threads 2]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
if __name__ == "__main__" and "--worker" in sys.argv:  # the code under test: the baseline's or this tree's
    sys.path.insert(0, sys.argv[sys.argv.index("--worker") + 2])
else:
    sys.path.insert(0, str(ROOT))
os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402

from pipeline.grasping.generative import generation as GN  # noqa: E402
from pipeline.grasping.generative import model as G  # noqa: E402

#: The code before the compiled objective (`grasping.gm.kernels`: "jit"; docs/generative.md, "Speed").  The
#: numpy path stays in this tree as `grasping.gm.kernels: numpy` (the tests' reference).
BASELINE_REV = "b352b42"
SETTINGS = {
    "notes": {"n_seeds": 100_000, "query_kernels": 5000, "anneal_steps": (30, 470)},
    "default": {"n_seeds": 30_000, "query_kernels": 500, "anneal_steps": (10, 90), "config_beta": 0.3},
}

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
    from pipeline.sim import candidates as K
    from pipeline.sim import rollout as R
    from tests.helpers import gm as GMH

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


PHASES = [
    ("query density build (Eq. 5.7)", "query_density"),
    ("collision field", "collision_field"),
    ("seeding (draws, FK of the seeded link)", "seeding"),
    ("seed evaluation: density", "seed_density"),
    ("seed evaluation: collision", "seed_collision"),
    ("seed evaluation: FK", "seed_fk"),
    ("seed evaluation: configuration", "seed_config"),
    ("annealing: density", "anneal_density"),
    ("annealing: collision", "anneal_collision"),
    ("annealing: FK", "anneal_fk"),
    ("annealing: configuration", "anneal_config"),
    ("annealing: fused step (compiled kernels)", "anneal_fused"),
    ("annealing: moves + Metropolis", "anneal_anneal_moves"),
    ("selection + waypoints", "selection"),
]


def reference_clouds(views: Path, n: int) -> list:
    """Surface clouds of the first `n` reference views of a views parquet (as `generate_gm` computes them)."""
    from pipeline.core.formats import read_parquet
    from pipeline.grasping.generative import surface as SF
    from pipeline.sim.views import decode_cloud

    refs = read_parquet(views)
    out = []
    for _, ref in refs[refs["reference"]].head(n).iterrows():
        pts, _ = decode_cloud(ref)
        out.append(SF.surface_features(pts, eye=np.asarray(ref["eye"]), radius=G.GMParams().feature_radius))
    print(f"{len(out)} reference clouds of {views}: {[len(c) for c in out]} points")
    return out


def worker(spec_path: Path) -> None:
    """One timed generation per repeat with the `pipeline` on sys.path (the baseline's or this tree's); prints one
    JSON line per repeat."""
    from pipeline.grasping.generative.surface import SurfaceCloud

    spec = json.loads(spec_path.read_text())
    models = [G.load_model(f) for f in sorted(Path(spec["models"]).glob("*.npz"))]
    params = G.GMParams(**{**spec["params"], "anneal_steps": tuple(spec["params"]["anneal_steps"])})
    walls, cpus, ns, lls, timings = [], [], [], [], {}
    with np.load(spec["clouds"][0]) as z:  # untimed warm-up: the compiled kernels' cache load (once per job)
        cloud = SurfaceCloud(**{k: z[k] for k in z.files})
    cpu = time.process_time()
    warm = G.GMParams(**{**params.__dict__, "n_seeds": 2000, "anneal_steps": (1, 1), "query_kernels": 100})
    GN.generate(models, cloud, np.random.default_rng(0), warm, n_select=spec["select"])
    warm_cpu = time.process_time() - cpu
    for path in spec["clouds"]:  # means over the clouds (scenes)
        with np.load(path) as z:
            cloud = SurfaceCloud(**{k: z[k] for k in z.files})
        cpu, t = time.process_time(), time.perf_counter()
        g = GN.generate(models, cloud, np.random.default_rng(spec["seed"]), params, n_select=spec["select"])
        cpus.append(time.process_time() - cpu)
        walls.append(time.perf_counter() - t)
        ns.append(len(g))
        lls += [float(x) for x in g.log_likelihood[:5]]
        for k, v in g.timings.items():
            timings[k] = timings.get(k, 0.0) + v / len(spec["clouds"])
    print(json.dumps({"wall": float(np.mean(walls)), "cpu": float(np.mean(cpus)), "n": float(np.mean(ns)),
                      "timings": timings, "ll": lls, "scenes": len(walls), "warm_cpu": warm_cpu}))  # fmt: skip


def run_worker(root: Path, spec: dict, folder: Path) -> dict:
    path = folder / "spec.json"
    path.write_text(json.dumps(spec))
    env = {**os.environ, "PYTHONPATH": str(root), "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    out = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--worker", str(path), str(root)],
                         capture_output=True, text=True, env=env, check=True)  # fmt: skip
    return json.loads(out.stdout.strip().splitlines()[-1])


def baseline_tree(rev: str, folder: Path) -> Path:
    """The `pipeline` package of revision `rev` of this repository, extracted under `folder`."""
    dest = folder / f"baseline-{rev}"
    dest.mkdir()
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev, "pipeline"], capture_output=True, check=True)
    subprocess.run(["tar", "-x", "-C", str(dest)], input=archive.stdout, check=True)
    return dest


def report(label: str, name: str, r: dict) -> None:
    tm = r["timings"]
    per_k = r["wall"] * 1000 / max(r["n"], 1)
    print(
        f"  {label}: {r['n']:.0f} ranked candidates, {r['wall']:.2f} s wall ({per_k:.2f} s per 1,000), "
        f"{r['cpu']:.2f} s CPU (means over {r['scenes']} cloud(s)); top log-likelihoods {np.round(r['ll'][:3], 2)}; "
        f"warm-up {r.get('warm_cpu', 0):.2f} CPU s"
    )
    if label == "new":
        for text, key in PHASES:
            v = tm.get(key, 0.0)
            print(f"      {text:42s} {v:6.2f} s  {100 * v / tm['total']:5.1f} %")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--settings", nargs="+", choices=list(SETTINGS), default=list(SETTINGS))
    ap.add_argument("--baseline-rev", default=BASELINE_REV, help="git revision timed as the baseline")
    ap.add_argument("--no-baseline", action="store_true")
    ap.add_argument("--grasps", type=int, default=10)
    ap.add_argument("--views", type=int, default=7)
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--select", type=int, default=100)
    ap.add_argument("--threads", type=int, default=2, help="objective threads at the notes' settings (2 cores)")
    ap.add_argument("--cache", type=Path, default=None, help="folder to keep the learned models in (npz)")
    ap.add_argument("--models-dir", type=Path, default=None, help="a learn_generative folder of models instead")
    ap.add_argument("--ref-views", type=Path, default=None,
                    help="a views parquet: the default settings run on its first --scenes reference clouds")  # fmt: skip
    ap.add_argument("--scenes", type=int, default=4)
    ap.add_argument("--worker", nargs=2, default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        return worker(Path(args.worker[0]))
    from tests.helpers import gm as GMH

    t = time.perf_counter()
    cached = sorted(args.cache.glob("model-*.npz")) if args.cache else []
    if args.models_dir:
        models = [G.load_model(f) for f in sorted(args.models_dir.glob("*.npz"))]
    elif len(cached) == args.grasps * args.views:
        models = [G.load_model(f) for f in cached]
    else:
        models = build_models(args.grasps, args.views)
        if args.cache:
            for i, m in enumerate(models):
                G.save_model(m, args.cache / f"model-{i:03d}.npz")
    links = sum(len(m.contacts) for m in models)
    print(f"{len(models)} models, {links} contact models ({links / len(models):.1f} links per model), "
          f"setup {time.perf_counter() - t:.0f} s")  # fmt: skip
    big = GMH.primitive_scene("can", (CAN[0] * 1.1, CAN[1] * 1.1), with_hand=False)
    cloud = GMH.view_cloud(big, (0.45, -0.35, 0.5), rng=np.random.default_rng(5))
    print(f"reference cloud: {len(cloud)} points")
    scene_clouds = reference_clouds(args.ref_views, args.scenes) if args.ref_views else [cloud]
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        (tmp / "models").mkdir()
        for i, m in enumerate(models):
            G.save_model(m, tmp / "models" / f"model-{i:03d}.npz")
        np.savez(tmp / "cloud.npz", **{k: v for k, v in cloud.__dict__.items() if v is not None})
        for i, c in enumerate(scene_clouds):
            np.savez(tmp / f"scene-{i}.npz", **{k: v for k, v in c.__dict__.items() if v is not None})
        trees = {"new": ROOT}
        if not args.no_baseline:
            trees = {"old": baseline_tree(args.baseline_rev, tmp), **trees}
        for name in args.settings:
            threads = args.threads if name == "notes" else 1
            what = "wall s per 1,000 candidates" if name == "notes" else "CPU s per scene"
            print(f"\n{name} settings {SETTINGS[name]}, {threads} thread(s); compared: {what}")
            res = {k: [] for k in trees}
            for r in range(args.repeats):
                for label, root in trees.items():
                    load = os.getloadavg()[0]
                    clouds = [str(tmp / "cloud.npz")] if name == "notes" else \
                        [str(tmp / f"scene-{i}.npz") for i in range(len(scene_clouds))]  # fmt: skip
                    spec = {"models": str(tmp / "models"), "clouds": clouds, "seed": r,
                            "select": args.select, "params": {**SETTINGS[name], "threads": threads}}  # fmt: skip
                    res[label].append(run_worker(root, spec, tmp))
                    print(f" repeat {r}, load average before {load:.1f}")
                    report(label, name, res[label][-1])
            key = (lambda x: x["wall"] * 1000 / max(x["n"], 1)) if name == "notes" else (lambda x: x["cpu"])
            med = {k: float(np.median([key(x) for x in v])) for k, v in res.items()}
            line = ", ".join(f"{k} {v:.2f} s" for k, v in med.items())
            if "old" in med:
                ratios = [key(a) / key(b) for a, b in zip(res["old"], res["new"])]
                line += f"; old / new = {med['old'] / med['new']:.2f}x (per repeat: {np.round(ratios, 2).tolist()})"
            print(f" {name}: {what} (median of {args.repeats}, old and new interleaved): {line}")
    print(f"load average after: {os.getloadavg()[0]:.1f} (2 cores; other engineers' jobs share them)")


if __name__ == "__main__":
    main()
