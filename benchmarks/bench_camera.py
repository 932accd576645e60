"""A full depth view (GL depth + segmentation in one render pass, the noise model, the colourised image: what the
render_views stage does per view) against the bare renderer (`mujoco.Renderer` depth only) in the same run,
interleaved so that load from other jobs hits both alike; then the ray-cast path and the reference view's cloud
(Sections 5.3, 5.4).  Goal: full view <= 3 x bare.

    MUJOCO_GL=egl .venv/bin/python benchmarks/bench_camera.py [--frames 40] [--object results/objects/mug_00/model.xml]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from pipeline.sim import camera as C  # noqa: E402
from pipeline.sim import colourise as COL  # noqa: E402
from pipeline.sim import depth_noise as DN  # noqa: E402
from pipeline.sim import scenes as S  # noqa: E402
from tests.helpers.scenes import scene_row  # noqa: E402


def timed(fn) -> float:
    t = time.perf_counter()
    fn()
    return time.perf_counter() - t


def rate(fn, n: int) -> float:
    fn()
    return n / sum(timed(fn) for _ in range(n))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=40)
    ap.add_argument("--object", default=None)
    args = ap.parse_args()
    row = scene_row(scene_id="bench", yaw=0.3)
    source = args.object or S.primitive_object_xml("can", (0.033, 0.06))
    scene = S.build_scene(row, source, with_hand=False)
    eye, tgt = S.camera_eye(0.7, np.deg2rad(40), 0.6), np.array([0.01, 0.0, 0.0])
    rng = np.random.default_rng(0)
    noise = DN.NoiseModel()
    n = args.frames
    load0 = os.getloadavg()[0]
    print(
        f"object: {'primitive can' if args.object is None else args.object} ({scene.model.ngeom} geoms); 640x480; "
        f"MUJOCO_GL={os.environ.get('MUJOCO_GL')}; load average {load0:.1f} (2-core machine: above 2 means shared)"
    )
    results: dict[str, float] = {}
    try:
        cam = C.DepthCamera(scene, backend="gl")
        cam.set_state(S.settled_qpos(scene))
        cam.frame(eye, tgt)  # the camera pose, so the bare renderer sees the same view
        renderer = mujoco.Renderer(scene.model, cam.intr.height, cam.intr.width)
        renderer.enable_depth_rendering()
        opt = mujoco.MjvOption()
        opt.geomgroup[:] = cam.geomgroup

        def bare():
            renderer.update_scene(cam.data, camera=cam.cam, scene_option=opt)
            renderer.render()

        def full():
            C.full_view(cam, eye, tgt, DN.noise_fields(rng, (cam.intr.height, cam.intr.width), noise), noise)

        bare(), full()
        t_bare, t_full = [], []
        for _ in range(n):  # interleaved: one of each, n times
            t_bare.append(timed(bare))
            t_full.append(timed(full))
        b, f = float(np.median(t_bare)), float(np.median(t_full))
        results["bare renderer (mujoco.Renderer depth only)"] = 1 / b
        results["gl full view (depth+seg pass, noise, image)"] = 1 / f
        results["gl frame (depth + segmentation, one pass)"] = rate(lambda: cam.frame(eye, tgt), n)
        fr = cam.frame(eye, tgt)
        results["  noise model on the object's pixels"] = rate(
            lambda: cam.noisy(fr, DN.noise_fields(rng, fr.depth.shape, noise), noise, region=cam.object_pixels(fr)),
            n,
        )
        view = C.full_view(cam, eye, tgt, rng, noise)
        results["  colourised image"] = rate(lambda: COL.colourise(view.depth, view.mask, cam.intr.f), n)
        results["  + reference cloud and PCA normals"] = rate(
            lambda: C.object_cloud(cam, view.frame, view.depth, np.zeros(3), noise), n
        )
        renderer.close()
        cam.close()
        print(
            f"full view / bare render (medians of {n} interleaved pairs): {f / b:.2f} x "
            f"({1000 * f:.1f} vs {1000 * b:.1f} ms); load average {load0:.1f} -> {os.getloadavg()[0]:.1f}"
        )
    except Exception as err:  # no GL here
        print(f"GL path unavailable: {err}")
    ray = C.DepthCamera(scene, backend="ray")
    ray.set_state(S.settled_qpos(scene))
    m = max(3, n // 8)
    results["ray-cast frame (mj_multiRay)"] = rate(lambda: ray.frame(eye, tgt), m)
    results["ray-cast full view"] = rate(lambda: C.full_view(ray, eye, tgt, rng, noise), m)
    for name, fps in results.items():
        print(f"{name:46s} {fps:7.1f} frames/s  ({1000 / fps:6.1f} ms)")


if __name__ == "__main__":
    main()
