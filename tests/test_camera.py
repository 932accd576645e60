"""The simulated depth sensor: GL and ray-cast paths agree, a box at a known distance reads back within the noise
model's bounds, the calibration shift, segmentation, normals and the colourised image."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from scipy import stats  # noqa: E402

from pipeline.core import transforms as T  # noqa: E402
from pipeline.sim import camera as C  # noqa: E402
from pipeline.sim import scenes as S  # noqa: E402


def box_scene(size=(0.04, 0.03, 0.05), yaw=0.0):
    row = dict(
        scene_id="t",
        placement="upright_turn",
        scale=1.0,
        mass_kg=0.3,
        friction=0.8,
        pos_x=0.0,
        pos_y=0.0,
        quat=T.yaw_quat(yaw).tolist(),
    )
    return S.build_scene(row, S.primitive_object_xml("box", size), with_hand=False)


def _try_gl() -> bool:
    from pipeline.sim.stages import resolve_backend

    return resolve_backend("auto") == "gl"


GL = _try_gl()


def test_intrinsics_carmine():
    intr = C.Intrinsics()
    assert intr.width == 640 and intr.height == 480
    assert 57 < intr.fovx_deg < 59 and intr.f == pytest.approx(579.4, abs=0.5)


@pytest.mark.skipif(not GL, reason="no EGL/OSMesa here")
def test_gl_and_ray_agree_within_1mm():
    sc = box_scene(yaw=0.4)
    eye, tgt = S.camera_eye(0.7, np.deg2rad(40), 0.6), np.array([0.01, 0.02, 0.0])
    with C.DepthCamera(sc, backend="ray") as cr, C.DepthCamera(sc, backend="gl") as cg:
        fr, fg = cr.frame(eye, tgt), cg.frame(eye, tgt)
    both = (fr.depth > 0) & (fg.depth > 0)
    assert both.mean() > 0.5
    diff = np.abs(fr.depth - fg.depth)[both]
    assert np.percentile(diff, 99.9) < 1e-3
    obj_r, obj_g = np.isin(fr.geom, sc.object_geoms), np.isin(fg.geom, sc.object_geoms)
    assert obj_r.sum() > 1000 and (obj_r != obj_g).mean() < 1e-3


def test_box_at_known_distance_reads_back_within_noise_bounds():
    """Camera 0.6 m in front of a box face, looking straight at it: noisy depth of the face = 0.6 m within
    4.5 sigma(z) + one disparity quantum (1600 pixels: a 3-sigma bound would be crossed) per pixel, and the mean within a few millimetres."""
    sc = box_scene(size=(0.05, 0.08, 0.08))
    d = 0.6
    eye, tgt = np.array([0.05 + d, 0.0, 0.08]), np.array([0.0, 0.0, 0.08])
    noise = C.NoiseModel()
    with C.DepthCamera(sc, backend="ray") as cam:
        frame = cam.frame(eye, tgt)
        z = cam.noisy(frame, np.random.default_rng(1), noise)
    h, w = z.shape
    face = np.isin(frame.geom, sc.object_geoms)
    centre = np.zeros_like(face)
    centre[h // 2 - 20 : h // 2 + 20, w // 2 - 20 : w // 2 + 20] = True
    assert np.allclose(frame.depth[centre], d, atol=1e-6)  # ideal path: exact
    vals = z[centre & face & (z > 0)]
    assert len(vals) > 0.95 * (centre & face).sum()  # a face seen head-on hardly drops out
    bound = 4.5 * noise.sigma(d) + noise.quantum(d, cam.intr.f)
    assert np.all(np.abs(vals - d) < bound + 1e-4)
    assert abs(vals.mean() - d) < 0.002
    assert vals.std() > 0.3 * noise.sigma(d)  # the noise is there


def test_projector_shadow():
    """A shadow band on the table beside the box, and no depth there.  Grazing dropouts are switched off (threshold
    89.9 deg) so that every zero in the band is the shadow's; test_grazing_dropouts tests them."""
    sc = box_scene(size=(0.04, 0.04, 0.08))
    eye, tgt = S.camera_eye(0.0, np.deg2rad(30), 0.6), np.zeros(3)
    with C.DepthCamera(sc, backend="ray") as cam:
        frame = cam.frame(eye, tgt)
        z = cam.noisy(frame, np.random.default_rng(0), C.NoiseModel(grazing_start_deg=89.9, grazing_full_deg=90))
        shadow = cam._shadowed(cam.points(frame), frame.depth > 0, eye + frame.rot[:, 0] * 0.075, frame.rot)
    table = frame.geom == sc.table_geom
    assert shadow.sum() > 100 and table[shadow].all()  # a shadow band on the table beside the box
    assert (z[shadow] == 0).all()


def _low_view_of_the_table():
    """A camera 8 deg above the table looking across it: table incidence angles from about 60 deg (near) to about
    86 deg (the far edge), each pixel's angle known from the geometry alone (the table's normal is +z)."""
    sc = box_scene(size=(0.02, 0.02, 0.03))
    eye, tgt = S.camera_eye(0.0, np.deg2rad(8), 0.6), np.zeros(3)
    cam = C.DepthCamera(sc, backend="ray")
    frame = cam.frame(eye, tgt)
    rays = cam.rays.reshape(frame.depth.shape + (3,)) @ frame.rot.T
    angle = np.degrees(np.arccos(np.abs(rays[..., 2])))
    table = (frame.geom == sc.table_geom) & (frame.depth > 0)
    return cam, frame, angle, table


def test_grazing_dropouts():
    """Dropout probability 0 below `grazing_start_deg`, rising linearly to 1 at `grazing_full_deg` (Section 5.4's
    Kinect-style sensor): no losses below 70 deg, all lost beyond 85 deg, and in between as many as the linear law
    predicts (within 4 binomial standard deviations per 5-degree band).  Shadows and the range limits are off, so
    every lost pixel is a grazing dropout."""
    cam, frame, angle, table = _low_view_of_the_table()
    noise = C.NoiseModel(shadow=False, min_range=0.0, max_range=100.0)
    with cam:
        z = cam.noisy(frame, np.random.default_rng(11), noise)
    lost = table & (z == 0)
    start, full = noise.grazing_start_deg, noise.grazing_full_deg
    assert (start, full) == (70.0, 85.0)
    below, beyond = table & (angle < start - 0.1), table & (angle > full + 0.1)
    assert below.sum() > 10000 and beyond.sum() > 100
    assert not lost[below].any()
    assert lost[beyond].all()
    p = np.clip((angle - start) / (full - start), 0, 1)
    for lo in (70, 75, 80):
        band = table & (angle >= lo) & (angle < lo + 5)
        expected, sd = p[band].sum(), np.sqrt((p[band] * (1 - p[band])).sum())
        assert band.sum() > 1000 and abs(lost[band].sum() - expected) < 4 * sd, (lo, lost[band].sum(), expected)


def test_grazing_dropouts_with_the_default_model():
    """With every part of the default noise model on, the table beyond 85 deg incidence reads nothing, and between
    80 and 85 deg the linear law's share of it."""
    cam, frame, angle, table = _low_view_of_the_table()
    with cam:
        z = cam.noisy(frame, np.random.default_rng(12), C.NoiseModel())
    beyond = table & (angle > 85.1)
    assert beyond.sum() > 100 and (z[beyond] == 0).all()
    band = table & (angle >= 80) & (angle < 85)  # all within range here (0.42-0.84 m)
    p = np.clip((angle[band] - 70) / 15, 0, 1)
    assert band.sum() > 10000 and abs((z[band] == 0).mean() - p.mean()) < 0.02  # the small box's shadow aside


def test_min_and_max_range():
    """Readings nearer than `min_range` or farther than `max_range` are lost; in between they stay (away from the
    limits by the noise's reach).  Range limits narrowed to 0.5-0.8 m so that one view of the table crosses both."""
    sc = box_scene()
    eye, tgt = S.camera_eye(0.3, np.deg2rad(45), 0.6), np.zeros(3)
    noise = C.NoiseModel(shadow=False, grazing_start_deg=89.9, grazing_full_deg=90, min_range=0.5, max_range=0.8)
    with C.DepthCamera(sc, backend="ray") as cam:
        frame = cam.frame(eye, tgt)
        z = cam.noisy(frame, np.random.default_rng(13), noise)
        margin = 5 * noise.sigma(frame.depth) + noise.quantum(frame.depth, cam.intr.f)
    ideal = frame.depth
    seen = ideal > 0
    assert np.all((z == 0) | ((z >= noise.min_range) & (z <= noise.max_range)))
    near = seen & (ideal < noise.min_range - margin)
    far = seen & (ideal > noise.max_range + margin)
    inside = seen & (ideal > noise.min_range + margin) & (ideal < noise.max_range - margin)
    assert near.sum() > 1000 and far.sum() > 1000 and inside.sum() > 1000
    assert (z[near] == 0).all() and (z[far] == 0).all()
    assert (z[inside] > 0).all()
    # the defaults are the Carmine 1.09's range
    assert (C.NoiseModel().min_range, C.NoiseModel().max_range) == (0.35, 3.5)


def test_calibration_shift_is_n_0_0_4_cm_per_axis():
    """Figure 5.9: one shift vector per cloud, each coordinate N(0, sigma = 0.4 cm), independent."""
    sigma = C.NoiseModel().calibration_sigma
    assert sigma == 0.004
    rng = np.random.default_rng(14)
    shifts = np.array([C.calibration_shift(rng, sigma) for _ in range(4000)])
    for axis in range(3):
        assert stats.kstest(shifts[:, axis], stats.norm(0, 0.004).cdf).pvalue > 1e-3, axis
    assert np.allclose(shifts.std(axis=0), 0.004, rtol=0.05)
    corr = np.corrcoef(shifts.T)
    assert np.all(np.abs(corr[np.triu_indices(3, 1)]) < 0.1)


def test_object_cloud_draws_its_shift_with_the_models_sigma():
    sc = box_scene()
    eye, tgt = S.camera_eye(1.0, np.deg2rad(45), 0.6), np.zeros(3)
    with C.DepthCamera(sc, backend="ray") as cam:
        frame = cam.frame(eye, tgt)
        for sigma in (0.004, 0.02):
            cloud = C.object_cloud(
                cam, frame, frame.depth, np.random.default_rng(15), C.NoiseModel(calibration_sigma=sigma)
            )
            assert np.array_equal(cloud["shift"], C.calibration_shift(np.random.default_rng(15), sigma))


def test_calibration_shift_and_cloud():
    sc = box_scene()
    eye, tgt = S.camera_eye(1.0, np.deg2rad(45), 0.6), np.zeros(3)
    rng = np.random.default_rng(3)
    with C.DepthCamera(sc, backend="ray") as cam:
        frame = cam.frame(eye, tgt)
        ideal = C.object_cloud(cam, frame, frame.depth, np.random.default_rng(5), C.NoiseModel(enabled=False))
        shifted = C.object_cloud(cam, frame, frame.depth, np.random.default_rng(5), C.NoiseModel())
        z = cam.noisy(frame, rng)
        cloud = C.object_cloud(cam, frame, z, rng)
    # one shift vector for the whole cloud (Figure 5.9)
    delta = shifted["points"] - ideal["points"]
    assert np.allclose(delta, delta[0], atol=1e-6) and np.allclose(delta[0], shifted["shift"], atol=1e-6)
    # object points only: inside the box (within noise and the shift)
    p = cloud["points"] - cloud["shift"]
    assert len(p) > 500
    assert np.all(np.abs(p[:, 0]) < 0.04 + 0.01) and np.all(p[:, 2] > -0.01) and np.all(p[:, 2] < 0.11)
    # normals point towards the sensor and are unit
    n = ideal["normals"]
    assert np.allclose(np.linalg.norm(n, axis=1), 1, atol=1e-5)
    assert np.all(np.sum(n * (eye - ideal["points"]), axis=1) > 0)


def test_curvatures_of_a_sphere_and_colourised_image():
    # depth of a sphere of radius r seen head-on from far: mean curvature ~ 1/r, Gaussian ~ 1/r^2 (magnitudes)
    f, r, z0 = 580.0, 0.1, 0.6
    v, u = np.mgrid[0:101, 0:101] - 50.0
    x, y = u * z0 / f, v * z0 / f
    depth = z0 - np.sqrt(np.maximum(r**2 - x**2 - y**2, 0)) + r
    hm, kg = C.curvatures(depth, f, smooth_px=0)
    c = slice(45, 56)
    assert abs(abs(hm[c, c]).mean() - 1 / r) < 0.15 / r
    assert abs(kg[c, c].mean() - 1 / r**2) < 0.3 / r**2
    img = C.colourise(np.full((480, 640), 0.7), None, f, size=64)
    assert img.shape == (64, 64, 3) and img.dtype == np.uint8


@pytest.mark.skipif(not GL, reason="no EGL/OSMesa here")
def test_shadow_map_matches_shadow_rays():
    sc = box_scene(size=(0.04, 0.04, 0.08))
    eye, tgt = S.camera_eye(0.0, np.deg2rad(30), 0.6), np.zeros(3)
    with C.DepthCamera(sc, backend="ray") as cr, C.DepthCamera(sc, backend="gl") as cg:
        fr = cr.frame(eye, tgt)
        proj = eye + fr.rot[:, 0] * 0.075
        pts = cr.points(fr)
        rays = cr._shadowed(pts, fr.depth > 0, proj, fr.rot)
        smap = cg._shadowed_gl((pts - eye) @ fr.rot, fr.depth > 0, proj, fr.rot, 0.075)
    assert rays.sum() > 100
    assert (rays != smap).sum() < 0.1 * rays.sum()  # they differ only along the shadow's edges
