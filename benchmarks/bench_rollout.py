"""Grasp executor throughput: grasps/s and simulated s per wall s, against raw `mujoco.rollout` on the same
control sequences in the same run (Section 5.3.3; goal >= 6 grasps/s on 2 cores and >= 90% of the raw rate).

    .venv/bin/python benchmarks/bench_rollout.py [--grasps 32] [--threads 2] [--repeats 3] [--timestep 0.004]
                                                 [--object results/objects/mug_00/model.xml]

With `--run DIR` (a finished run folder, e.g. `.`): early exit against full length on the first `--grasps` GM
grasps of that run's training and test scenes (pipeline.sim.early_exit), alternating scene by scene so load hits
both alike; prints grasps/s of each, their ratio, the outcome agreement and every disagreement (goal: >= 2 x and
>= 99.5 % identical outcomes).

    .venv/bin/python benchmarks/bench_rollout.py --run . --grasps 1000
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from pipeline.sim import candidates as K  # noqa: E402
from pipeline.sim import hand as H  # noqa: E402
from pipeline.sim import rollout as R  # noqa: E402
from pipeline.sim import scenes as S
from tests.helpers.scenes import scene_row  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grasps", type=int, default=32)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--timestep", type=float, default=None, help="default: sim.physics.timestep of config.yaml")
    ap.add_argument("--object", default=None, help="a model.xml of the objects stage (default: a primitive can)")
    ap.add_argument("--chunk", type=int, default=None, help="with --run: candidates per call (default sim.executor)")
    ap.add_argument("--check-s", type=float, default=None, help="with --run: early-exit check period")
    ap.add_argument("--trial", action="store_true", help="with --run: the trial's criterion (5.6: lift 5 s, hold 5 s)")
    ap.add_argument("--run", default=None, help="a run folder: early exit vs full length on its GM grasps")
    args = ap.parse_args()
    if args.run:
        return early_exit_ab(Path(args.run), args.grasps, args.threads, args.chunk, args.check_s, args.trial)
    if args.timestep is None:
        import yaml

        from pipeline.config import validate_config

        cfg = validate_config(yaml.safe_load((Path(__file__).resolve().parent.parent / "config.yaml").read_text()))
        args.timestep = float(cfg["sim"]["physics"]["timestep"])

    row = scene_row(scene_id="bench")
    source = args.object or S.primitive_object_xml("can", (0.033, 0.06))
    scene = S.build_scene(row, source, physics={"timestep": args.timestep})
    rng = np.random.default_rng(0)
    w = np.stack(
        [K.side_power_grasp((rng.normal(0, 0.005), rng.normal(0, 0.005)), 0.033, 0.095)[0] for _ in range(args.grasps)]
    )
    c = np.broadcast_to(H.CLOSED, (args.grasps, H.NCTRL))
    timing = R.Timing()
    base = R.settled_state(scene, timing)
    init = R.initial_states(scene, base, w[:, 0])
    ctrl = R.control_sequence(w, c, scene.model.opt.timestep, timing)
    nstep = ctrl.shape[1]
    raw_t, full_t, outcomes = [], [], None
    with R.Executor(nthread=args.threads, chunk=args.grasps) as ex:
        ex.raw(scene.model, init[:2], ctrl[:2])  # warm the pool
        for _ in range(args.repeats):  # interleaved, so load from other jobs hits both alike
            t = time.perf_counter()
            ex.raw(scene.model, init, ctrl)
            raw_t.append(time.perf_counter() - t)
            t = time.perf_counter()
            outcomes = ex.run(scene, w, c, timing, base_state=base).outcomes
            full_t.append(time.perf_counter() - t)
    raw, full = args.grasps / min(raw_t), args.grasps / min(full_t)
    sim_s = nstep * scene.model.opt.timestep
    load = os.getloadavg()[0]
    print(
        f"object: {'primitive can' if args.object is None else args.object}; timestep {args.timestep} s; "
        f"{nstep} steps = {sim_s:.1f} s simulated per grasp; {args.threads} threads; load average {load:.1f}"
    )
    print(f"raw mujoco.rollout : {raw:6.2f} grasps/s  ({raw * sim_s:6.1f} simulated s per wall s)")
    print(f"executor           : {full:6.2f} grasps/s  ({full * sim_s:6.1f} simulated s per wall s)")
    print(f"executor / raw     : {100 * full / raw:5.1f} %   (best of {args.repeats})")
    print(f"outcomes           : {outcomes.outcome.value_counts().to_dict()}")


def early_exit_ab(
    run: Path, n: int, threads: int, chunk: int | None = None, check_s: float | None = None, trial: bool = False
) -> None:
    """Early exit against full length on the first `n` GM grasps of `run` (training scenes first, then test)."""
    import pandas as pd
    import yaml

    from pipeline.config import validate_config
    from pipeline.core.formats import read_parquet
    from pipeline.sim import catalog as CAT

    cfg = validate_config(yaml.safe_load((Path(__file__).resolve().parent.parent / "config.yaml").read_text()))
    sim = cfg["sim"]
    timing = R.Timing.from_config({**sim["executor"], **(cfg["trial"]["executor"] if trial else {})})
    chunk = chunk or int(sim["executor"]["chunk"])
    check_s = check_s or float(sim["executor"]["check_s"])
    jobs, left = [], n
    for split in ("train", "test"):
        for f in sorted((run / "results/grasping/candidates" / split).glob("*.parquet"), key=lambda p: int(p.stem)):
            scenes = read_parquet(run / "results/grasping/scenes" / split / f.name)
            cands = read_parquet(f)
            for _, row in scenes.iterrows():
                sub = cands[cands["scene_id"] == row["scene_id"]].head(left)
                if len(sub):
                    jobs.append((row, sub))
                    left -= len(sub)
                if left <= 0:
                    break
            if left <= 0:
                break
        if left <= 0:
            break
    wall = {"full": 0.0, "early": 0.0}
    tables = {"full": [], "early": []}
    with R.Executor(nthread=threads, chunk=chunk) as ex:
        for i, (row, sub) in enumerate(jobs):
            scene = S.build_scene(row.to_dict(), CAT.object_source(row, run), physics=CAT.physics_kwargs(sim),
                                  hand_settings=H.HandSettings.from_config(sim["physics"]))  # fmt: skip
            w, c = K.unpack(sub)
            base = R.settled_state(scene)
            order = ("full", "early") if i % 2 == 0 else ("early", "full")
            for mode in order:
                t = time.perf_counter()
                res = ex.run(scene, w, c, timing, base_state=base, early_exit=mode == "early",
                             check_s=check_s)  # fmt: skip
                wall[mode] += time.perf_counter() - t
                o = res.outcomes
                o["candidate_id"] = sub["candidate_id"].to_numpy()
                o["class_name"] = row["class_name"]
                tables[mode].append(o)
    full, early = (pd.concat(tables[m], ignore_index=True) for m in ("full", "early"))
    cols = ["outcome", "success", "counted", "table_collision", "start_contact"]
    same = (full[cols].to_numpy() == early[cols].to_numpy()).all(axis=1)
    g = len(full)
    print(
        f"{g} GM grasps of {len(jobs)} scenes from {run}; {threads} threads, chunk {chunk}, checks every {check_s} s; load average {os.getloadavg()[0]:.1f}"
    )
    print(f"full length : {g / wall['full']:6.2f} grasps/s ({wall['full']:.1f} s wall, "
          f"{full.sim_s.mean():.2f} s simulated per grasp)")  # fmt: skip
    print(f"early exit  : {g / wall['early']:6.2f} grasps/s ({wall['early']:.1f} s wall, "
          f"{early.sim_s.mean():.2f} s simulated per grasp)")  # fmt: skip
    print(f"early / full: {wall['full'] / wall['early']:5.2f} x")
    print(f"identical outcomes: {same.sum()}/{g} = {100 * same.mean():.2f} %")
    print(f"full outcomes : {full.outcome.value_counts().to_dict()}; success {int(full.success.sum())}")
    print(f"early outcomes: {early.outcome.value_counts().to_dict()}; success {int(early.success.sum())}")
    print(f"ended early   : {early.ended.value_counts().to_dict()}")
    if (~same).any():
        print("disagreements (scene, candidate, class, full -> early, ended, sim_s):")
        for i in np.flatnonzero(~same):
            f, e = full.iloc[i], early.iloc[i]
            print(f"  {f.scene_id} {f.candidate_id} {f.class_name}: {f.outcome}/{f.counted} -> {e.outcome}/{e.counted}"
                  f" ({e.ended or 'full'}, {e.sim_s:.2f} s); full lift {f.lift_gain_m:.3f} m, hold contact "
                  f"{f.hold_contact_frac:.2f}")  # fmt: skip


if __name__ == "__main__":
    main()
