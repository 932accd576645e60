"""The simulated depth sensor: GL and ray-cast paths agree, a box at a known distance reads back within the noise
model's bounds, the calibration shift, segmentation, normals and the colourised image."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from scipy import stats  # noqa: E402

from pipeline.core import transforms as T  # noqa: E402
from pipeline.sim import camera as C  # noqa: E402
from pipeline.sim import colourise as COL  # noqa: E402
from pipeline.sim import depth_noise as DN  # noqa: E402
from pipeline.sim import scenes as S  # noqa: E402
from tests.helpers.scenes import primitive_scene  # noqa: E402


def box_scene(size=(0.04, 0.03, 0.05), yaw=0.0):
    return primitive_scene("box", size, with_hand=False, yaw=yaw)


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
    noise = DN.NoiseModel()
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


@pytest.mark.parametrize("backend", ["ray", pytest.param("gl", marks=pytest.mark.skipif(not GL, reason="no GL"))])
def test_projector_shadow(backend):
    """A shadow band on the table beside the box (exact: a ray from the projector to each point), and no depth
    there: the noise model's shadow map loses its interior and all but a few edge pixels.  Grazing dropouts are
    switched off (threshold 89.9 deg) so that every zero in the band is the shadow's."""
    sc = box_scene(size=(0.04, 0.04, 0.08))
    eye, tgt = S.camera_eye(0.0, np.deg2rad(30), 0.6), np.zeros(3)
    with C.DepthCamera(sc, backend=backend) as cam:
        frame = cam.frame(eye, tgt)
        z = cam.noisy(frame, np.random.default_rng(0), DN.NoiseModel(grazing_start_deg=89.9, grazing_full_deg=90))
        shadow = DN.exact_shadow(cam, cam.points(frame), frame.depth > 0, eye + frame.rot[:, 0] * 0.075)
    table = frame.geom == sc.table_geom
    assert shadow.sum() > 1000 and table[shadow].all()  # a shadow band on the table beside the box
    assert (z[_inner(shadow)] == 0).all()
    assert (z[shadow] == 0).mean() > 0.99  # the map's 4 mm + 1 % tolerance lets a few edge pixels through


def _inner(mask):
    """Pixels of `mask` whose 3 x 3 neighbourhood is all in it.  Incidence comes from central differences of the
    point map (both backends), so a pixel on the image border or next to another surface has no local plane and
    drops out, as edge pixels of a structured-light sensor do; laws about the interior of a surface use these."""
    h, w = mask.shape
    inner = np.zeros_like(mask)
    inner[1:-1, 1:-1] = np.logical_and.reduce(
        [mask[1 + dy : h - 1 + dy, 1 + dx : w - 1 + dx] for dy in (-1, 0, 1) for dx in (-1, 0, 1)]
    )
    return inner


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
    return cam, frame, angle, _inner(table)


def test_grazing_dropouts():
    """Dropout probability 0 below `grazing_start_deg`, rising linearly to 1 at `grazing_full_deg` (Section 5.4's
    Kinect-style sensor): no losses below 70 deg, all lost beyond 85 deg, and in between as many as the linear law
    predicts (within 4 binomial standard deviations per 5-degree band).  Shadows and the range limits are off, so
    every lost pixel is a grazing dropout."""
    cam, frame, angle, table = _low_view_of_the_table()
    noise = DN.NoiseModel(shadow=False, min_range=0.0, max_range=100.0)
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
        z = cam.noisy(frame, np.random.default_rng(12), DN.NoiseModel())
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
    noise = DN.NoiseModel(shadow=False, grazing_start_deg=89.9, grazing_full_deg=90, min_range=0.5, max_range=0.8)
    with C.DepthCamera(sc, backend="ray") as cam:
        frame = cam.frame(eye, tgt)
        z = cam.noisy(frame, np.random.default_rng(13), noise)
        margin = 5 * noise.sigma(frame.depth) + noise.quantum(frame.depth, cam.intr.f)
    ideal = frame.depth
    seen = _inner(ideal > 0)
    assert np.all((z == 0) | ((z >= noise.min_range) & (z <= noise.max_range)))
    near = seen & (ideal < noise.min_range - margin)
    far = seen & (ideal > noise.max_range + margin)
    inside = seen & (ideal > noise.min_range + margin) & (ideal < noise.max_range - margin)
    assert near.sum() > 1000 and far.sum() > 1000 and inside.sum() > 1000
    assert (z[near] == 0).all() and (z[far] == 0).all()
    assert (z[inside] > 0).all()
    # the defaults are the Carmine 1.09's range
    assert (DN.NoiseModel().min_range, DN.NoiseModel().max_range) == (0.35, 3.5)


def test_calibration_shift_is_n_0_0_4_cm_per_axis():
    """Figure 5.9: one shift vector per cloud, each coordinate N(0, sigma = 0.4 cm), independent."""
    sigma = DN.NoiseModel().calibration_sigma
    assert sigma == 0.004
    rng = np.random.default_rng(14)
    shifts = np.array([DN.calibration_shift(rng, sigma) for _ in range(4000)])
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
                cam, frame, frame.depth, np.random.default_rng(15), DN.NoiseModel(calibration_sigma=sigma)
            )
            assert np.array_equal(cloud["shift"], DN.calibration_shift(np.random.default_rng(15), sigma))


def test_calibration_shift_and_cloud():
    sc = box_scene()
    eye, tgt = S.camera_eye(1.0, np.deg2rad(45), 0.6), np.zeros(3)
    rng = np.random.default_rng(3)
    with C.DepthCamera(sc, backend="ray") as cam:
        frame = cam.frame(eye, tgt)
        ideal = C.object_cloud(cam, frame, frame.depth, np.random.default_rng(5), DN.NoiseModel(enabled=False))
        shifted = C.object_cloud(cam, frame, frame.depth, np.random.default_rng(5), DN.NoiseModel())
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
    hm, kg = COL.curvatures(depth, f, smooth_px=0)
    c = slice(45, 56)
    assert abs(abs(hm[c, c]).mean() - 1 / r) < 0.15 / r
    assert abs(kg[c, c].mean() - 1 / r**2) < 0.3 / r**2
    img = COL.colourise(np.full((480, 640), 0.7), None, f, size=64)
    assert img.shape == (64, 64, 3) and img.dtype == np.uint8


@pytest.mark.skipif(not GL, reason="no EGL/OSMesa here")
def test_shadows_are_the_same_for_both_backends():
    """Both paths cast the projector's shadow rays from their own ideal frame: the same shadow band (the two frames
    differ on silhouette pixels only)."""
    sc = box_scene(size=(0.04, 0.04, 0.08))
    eye, tgt = S.camera_eye(0.0, np.deg2rad(30), 0.6), np.zeros(3)
    with C.DepthCamera(sc, backend="ray") as cr, C.DepthCamera(sc, backend="gl") as cg:
        fr, fg = cr.frame(eye, tgt), cg.frame(eye, tgt)
        proj = eye + fr.rot[:, 0] * 0.075
        sr = DN.exact_shadow(cr, cr.points(fr), fr.depth > 0, proj)
        sg = DN.exact_shadow(cg, cg.points(fg), fg.depth > 0, proj)
    assert sr.sum() > 100
    assert (sr != sg).sum() < 0.02 * sr.sum()


# ----------------------------------------------------------------------------------------------
# Backend independence: the same seed gives the same cloud and image whichever path made the frame
# ----------------------------------------------------------------------------------------------
def test_noise_fields_are_fixed_size_draws():
    """One 64-bit draw per pixel and the shift, whatever the frame: two generators of one seed give the same
    fields, and after drawing them are in the same state."""
    a, b = np.random.default_rng(4), np.random.default_rng(4)
    fa, fb = DN.noise_fields(a, (48, 64)), DN.noise_fields(b, (48, 64))
    assert fa.bits.shape == (48, 64) and np.array_equal(fa.bits, fb.bits) and np.array_equal(fa.shift, fb.shift)
    assert a.random() == b.random()
    u, g = fa.dropout(np.s_[:]), fa.axial(np.s_[:])
    assert (0 <= u).all() and (u < 1).all() and abs(g.mean()) < 0.05 and abs(g.std() - 1) < 0.05
    assert abs(np.corrcoef(u.ravel(), g.ravel())[0, 1]) < 0.05  # the two halves of a draw are independent
    assert stats.kstest(g.ravel(), "norm").pvalue > 1e-3


def test_the_noise_model_does_not_depend_on_the_backend_given_the_frame():
    """Everything after the ideal frame is shared: the same frame through either camera gives bit-identical noisy
    depth (shadow maps from the ray caster here for both, since the frame fixes what the shadow test sees)."""
    sc = box_scene(yaw=0.4)
    eye, tgt = S.camera_eye(0.7, np.deg2rad(40), 0.6), np.array([0.01, 0.02, 0.0])
    with C.DepthCamera(sc, backend="ray") as cam:
        frame = cam.frame(eye, tgt)
        region = cam.object_pixels(frame)
        z1 = cam.noisy(frame, np.random.default_rng(8), DN.NoiseModel(), region=region)
        z2 = cam.noisy(
            frame, DN.noise_fields(np.random.default_rng(8), frame.depth.shape), DN.NoiseModel(), region=region
        )
        full = cam.noisy(frame, np.random.default_rng(8), DN.NoiseModel())
    assert np.array_equal(z1, z2) and (z1 > 0).sum() > 1000
    assert np.array_equal(z1[region], full[region])  # restricting the work to the object changes none of its pixels


def _mesh_xml(vertices: np.ndarray) -> str:
    """An object of the objects stage's contract whose one geom is the convex mesh of `vertices` (frame at its base)."""
    vert = " ".join(f"{x:.6f}" for x in np.asarray(vertices).ravel())
    return (
        f'<mujoco><asset><mesh name="m" vertex="{vert}"/></asset><worldbody><body name="object">'
        '<freejoint name="object_free"/><geom name="object_part_000" type="mesh" mesh="m" mass="0.3"/>'
        "</body></worldbody></mujoco>"
    )


def _cylinder_mesh(r=0.035, h=0.11, n=40):
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    ring = np.column_stack([r * np.cos(a), r * np.sin(a)])
    return np.vstack([np.column_stack([ring, np.zeros(n)]), np.column_stack([ring, np.full(n, h)])])


def _ball_mesh(r=0.035, n=400):
    i = np.arange(n) + 0.5  # Fibonacci sphere
    phi, theta = np.arccos(1 - 2 * i / n), np.pi * (1 + 5**0.5) * i
    return r * np.column_stack([np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi), np.cos(phi) + 1])


def _render_both(src, seed=5):
    from pipeline.config import validate_config
    from pipeline.sim import stages as SS

    sim = validate_config({})["sim"]
    sim["camera"]["clouds"] = "all"
    rng = np.random.default_rng(21)
    row = dict(scene_id="b", placement="upright_turn", scale=1.0, mass_kg=0.3, friction=0.8, pos_x=0.01, pos_y=-0.01,
               quat=T.yaw_quat(0.7).tolist(), cam_azimuth=rng.uniform(0, 6.28, 4).tolist(),
               cam_elevation=np.radians(rng.uniform(30, 57, 4)).tolist(), cam_distance=rng.uniform(0.45, 0.75, 4).tolist(),
               cam_target=np.column_stack([rng.uniform(-0.05, 0.05, (4, 2)), np.zeros(4)]).tolist(), reference_view=0)  # fmt: skip
    out, left = {}, {}
    for backend in ("gl", "ray"):
        g = np.random.default_rng(seed)
        original, SS.object_source = SS.object_source, lambda r, root=".": src
        try:
            out[backend] = SS.render_scene_views(row, sim, g, backend)
        finally:
            SS.object_source = original
        left[backend] = g.random()
    assert left["gl"] == left["ray"]  # both consumed the same draws
    return out["gl"], out["ray"]


@pytest.mark.skipif(not GL, reason="no EGL/OSMesa here")
@pytest.mark.parametrize(
    "source",
    [S.primitive_object_xml("box", (0.04, 0.03, 0.05)), _mesh_xml(_cylinder_mesh()), _mesh_xml(_ball_mesh())],
    ids=["box", "cylinder mesh", "ball mesh"],
)
def test_same_seed_same_cloud_and_image_for_both_backends(source):
    """render_scene_views with either backend from one seed: the same random draws (same shifts, generators left in
    the same state), cloud sizes within 0.2 %, images equal within a few grey levels.  What remains different is
    the ideal frame: GL's float32 reversed-Z depth buffer (about 1e-7 relative, 0.1 micrometre at 0.6 m) against
    double-precision ray hits, and rasterisation against ray hits on silhouette pixels, which move a pixel here and
    there across a dropout, quantisation or segmentation threshold.  (The objects stage's objects are meshes, as
    here: both paths see the same triangles.)"""
    for a, b in zip(*_render_both(source)):
        assert a["shift"] == b["shift"]
        assert abs(a["n_points"] - b["n_points"]) <= 0.002 * b["n_points"] + 2, (a["n_points"], b["n_points"])
        ia, ib = SS_decode(a), SS_decode(b)
        obj = ia.any(-1) | ib.any(-1)
        diff = np.abs(ia - ib).max(-1)[obj]
        assert obj.sum() > 300 and (diff > 8).mean() < 0.01 and diff.mean() < 0.5, (diff.mean(), (diff > 8).mean())


@pytest.mark.skipif(not GL, reason="no EGL/OSMesa here")
@pytest.mark.parametrize("kind, size", [("can", (0.033, 0.06)), ("sphere", (0.033,))])
def test_primitives_differ_only_by_their_polygonised_rendering(kind, size):
    """GL draws spheres and cylinders as polygons (128 x 64 here): within 0.1 mm of the surface the rays hit, so the
    clouds agree within 0.5 %, but second differences of 0.01 mm still show in the curvature channels."""
    for a, b in zip(*_render_both(S.primitive_object_xml(kind, size))):
        assert a["shift"] == b["shift"]
        assert abs(a["n_points"] - b["n_points"]) <= 0.005 * b["n_points"] + 2, (a["n_points"], b["n_points"])
        ia, ib = SS_decode(a), SS_decode(b)
        obj = ia.any(-1) | ib.any(-1)
        assert np.abs(ia - ib)[..., 0][obj].mean() < 0.5  # the depth channel
        assert np.abs(ia - ib).max(-1)[obj].mean() < 4


def SS_decode(row):
    from pipeline.sim import views as SV

    return SV.decode_image(row).astype(int)


@pytest.mark.skipif(not GL, reason="no EGL/OSMesa here")
def test_an_object_only_gl_frame_equals_the_full_frame_in_its_window():
    sc = box_scene(yaw=0.4)
    eye, tgt = S.camera_eye(1.2, np.deg2rad(45), 0.6), np.zeros(3)
    with C.DepthCamera(sc, backend="gl") as cam:
        full, part = cam.frame(eye, tgt), cam.frame(eye, tgt, object_only=True)
    win = part.info["window"]
    assert np.array_equal(full.depth[win], part.depth[win]) and np.array_equal(full.geom[win], part.geom[win])
    assert np.array_equal(cam.object_pixels(full), cam.object_pixels(part))
    assert cam.object_pixels(full)[win].sum() == cam.object_pixels(full).sum()


def test_colourise_in_the_objects_window_equals_the_whole_image():
    """colourise computes curvature only in the object's box (plus a margin wider than the smoothing and the
    finite differences): the same image as the computation over the whole 224 x 224 image."""
    import cv2

    rng = np.random.default_rng(2)
    v, u = np.mgrid[0:480, 0:640]
    mask = (u - 300) ** 2 + ((v - 250) * 1.3) ** 2 < 70**2
    depth = np.where(mask, 0.6 - 1e-3 * np.sqrt(np.maximum(4900 - (u - 300) ** 2 - (v - 250) ** 2, 0)), 0.0)
    depth = (depth + mask * rng.normal(0, 1e-3, depth.shape)).astype(np.float32)
    depth[rng.random(depth.shape) < 0.05] = 0
    f = 579.4
    img = COL.colourise(depth, mask, f)
    # the whole-image reference (the definition)
    keep = (mask & (depth > 0))[10:470, 90:550]
    d = np.where(keep, depth[10:470, 90:550], 0).astype(np.float32)
    ds = cv2.resize(d, (224, 224), interpolation=cv2.INTER_AREA)
    ks = cv2.resize(keep.astype(np.float32), (224, 224), interpolation=cv2.INTER_AREA)
    inside = ks > 0.5
    z = np.where(inside, ds / np.maximum(ks, 1e-6), 0.0)
    hm, kg = COL.curvatures(z, f * 224 / 460, 1.0)
    ref = np.stack(
        [1 - np.clip((z - 0.3) / 0.9, 0, 1), 0.5 + 0.5 * np.tanh(hm / 30), 0.5 + 0.5 * np.tanh(kg / 900)], -1
    )
    ref[~inside] = 0
    ref = np.clip(np.round(ref * 255), 0, 255).astype(np.uint8)
    assert inside.sum() > 1000 and np.abs(img.astype(int) - ref).max() <= 1
