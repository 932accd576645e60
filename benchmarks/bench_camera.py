"""Depth frames per second: MuJoCo's renderer (GL: EGL or OSMesa), the ray-cast path (mj_multiRay), and the bare
renderer (one depth render, nothing else), plus the noise model and the colourised image (Sections 5.3, 5.4).

    MUJOCO_GL=egl .venv/bin/python benchmarks/bench_camera.py [--frames 20] [--object results/objects/mug_00/model.xml]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from pipeline.sim import camera as C  # noqa: E402
from pipeline.sim import scenes as S  # noqa: E402


def rate(fn, n: int) -> float:
    fn()
    t = time.perf_counter()
    for _ in range(n):
        fn()
    return n / (time.perf_counter() - t)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=20)
    ap.add_argument("--object", default=None)
    args = ap.parse_args()
    row = dict(
        scene_id="bench",
        placement="upright_turn",
        scale=1.0,
        mass_kg=0.3,
        friction=0.8,
        pos_x=0.0,
        pos_y=0.0,
        quat=[1, 0, 0, 0],
    )
    source = args.object or S.primitive_object_xml("can", (0.033, 0.06))
    scene = S.build_scene(row, source, with_hand=False)
    eye, tgt = S.camera_eye(0.7, np.deg2rad(40), 0.6), np.array([0.01, 0.0, 0.0])
    rng = np.random.default_rng(0)
    n = args.frames
    print(
        f"object: {'primitive can' if args.object is None else args.object} ({scene.model.ngeom} geoms); "
        f"640x480; MUJOCO_GL={os.environ.get('MUJOCO_GL')}; load average {os.getloadavg()[0]:.1f}"
    )
    results = {}
    try:
        cam = C.DepthCamera(scene, backend="gl")
        r = cam._renderer
        cam.frame(eye, tgt)
        r.enable_depth_rendering()

        def bare():
            r.update_scene(cam.data, camera=cam.cam, scene_option=cam._opt)
            r.render()

        results["bare renderer (depth only)"] = rate(bare, n)
        r.disable_depth_rendering()
        results["gl frame (depth + segmentation)"] = rate(lambda: cam.frame(eye, tgt), n)
        results["gl frame + noise (shadow map)"] = rate(lambda: cam.noisy(cam.frame(eye, tgt), rng), n)
        results["gl full view (+ colourised image)"] = rate(
            lambda: C.colourise(cam.noisy(f := cam.frame(eye, tgt), rng), C.object_mask(cam, f, f.depth), cam.intr.f), n
        )
        cam.close()
    except Exception as err:  # no GL here
        print(f"GL path unavailable: {err}")
    ray = C.DepthCamera(scene, backend="ray")
    m = max(3, n // 4)
    results["ray-cast frame (mj_multiRay)"] = rate(lambda: ray.frame(eye, tgt), m)
    results["ray-cast frame + noise (shadow rays)"] = rate(lambda: ray.noisy(ray.frame(eye, tgt), rng), m)
    for name, fps in results.items():
        print(f"{name:40s} {fps:7.1f} frames/s  ({1000 / fps:6.1f} ms)")


if __name__ == "__main__":
    main()
