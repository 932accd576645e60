"""Grasp executor throughput: grasps/s and simulated s per wall s, against raw `mujoco.rollout` on the same
control sequences in the same run (Section 5.3.3; goal >= 6 grasps/s on 2 cores and >= 90% of the raw rate).

    .venv/bin/python benchmarks/bench_rollout.py [--grasps 32] [--threads 2] [--repeats 3] [--timestep 0.004]
                                                 [--object results/objects/mug_00/model.xml]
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
    args = ap.parse_args()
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


if __name__ == "__main__":
    main()
