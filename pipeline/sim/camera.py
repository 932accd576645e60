"""The simulated depth sensor (thesis Sections 5.3 and 5.4, Figures 5.4, 5.8 and 5.9).

A Carmine 1.09-like camera: 640 x 480 pixels, about 58 x 45 degrees field of view (square pixels, fx = fy = 579).
Depth comes from one of two paths that agree within 1 mm on shared pixels (tests/sim/test_camera.py):

- `gl`: MuJoCo's offscreen renderer (`MUJOCO_GL=egl`: Mesa's software EGL works without a GPU; or `osmesa`), one
  render pass whose depth buffer and segmentation colours are read back together (`mjr_render` + `mjr_readPixels`
  with MuJoCo's segmentation flags);
- `ray`: one `mujoco.mj_multiRay` call through every pixel centre (no OpenGL at all).

The ideal depth goes through the Kinect-style noise model of Section 5.4 (`pipeline.sim.depth_noise`: projector
shadow, grazing dropouts, axial noise, disparity quantisation, Figure 5.9's calibration shift).  Object points are
segmented from the table by the hit geom, normals come from PCA over neighbours oriented towards the sensor
(`object_cloud`), and the colourised image of Section 5.3 (`pipeline.sim.colourise`: depth, mean curvature,
Gaussian curvature; middle 460 x 460 crop resized to 224 x 224) is computed from the noisy depth (`full_view`).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np

from pipeline.core.masks import mask_bbox
from pipeline.core.transforms import look_at
from pipeline.sim.colourise import colourise
from pipeline.sim.depth_noise import NoiseFields, NoiseModel, calibration_shift, noisy_depth
from pipeline.sim.scenes import Scene, camera_eye

CAMERA_NAME = "depth_camera"


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics; the defaults are a Carmine 1.09 (640 x 480, 45 deg vertical, ~58 deg horizontal)."""

    width: int = 640
    height: int = 480
    fovy_deg: float = 45.0

    @classmethod
    def from_config(cls, camera: Mapping[str, Any]) -> Intrinsics:
        """From the validated config section `sim.camera`."""
        return cls(int(camera["width"]), int(camera["height"]), float(camera["fovy_deg"]))

    @property
    def f(self) -> float:
        return (self.height / 2) / math.tan(math.radians(self.fovy_deg) / 2)

    @property
    def cx(self) -> float:
        return self.width / 2 - 0.5

    @property
    def cy(self) -> float:
        return self.height / 2 - 0.5

    @property
    def fovx_deg(self) -> float:
        return math.degrees(2 * math.atan(self.width / (2 * self.f)))

    def matrix(self) -> np.ndarray:
        return np.array([[self.f, 0, self.cx], [0, self.f, self.cy], [0, 0, 1.0]])


def add_camera(spec: mujoco.MjSpec, intr: Intrinsics = Intrinsics()) -> None:
    """A world-fixed camera whose pose `DepthCamera` moves per view (model.cam_pos/cam_quat)."""
    spec.worldbody.add_camera(name=CAMERA_NAME, pos=[0, 0, 1], fovy=intr.fovy_deg)


def pixel_rays(intr: Intrinsics) -> np.ndarray:
    """(H, W, 3) unit ray directions in the camera frame (x right, y up, looking along -z), pixel centres."""
    u = np.arange(intr.width)
    v = np.arange(intr.height)
    uu, vv = np.meshgrid(u, v)
    d = np.stack([(uu - intr.cx) / intr.f, -(vv - intr.cy) / intr.f, -np.ones_like(uu, dtype=float)], -1)
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


@dataclass
class Frame:
    """One depth frame: z-depth (0 where invalid), hit geom (-1 none), camera pose, optional normals (world)."""

    depth: np.ndarray
    geom: np.ndarray
    eye: np.ndarray
    rot: np.ndarray  # camera-to-world
    normals: np.ndarray | None = None
    info: dict = field(default_factory=dict)


def gl_available() -> bool:
    return os.environ.get("MUJOCO_GL", "").lower() in ("egl", "osmesa", "glfw")


class DepthCamera:
    """Depth frames of a scene model (built without the hand) from arbitrary camera poses."""

    def __init__(self, scene: Scene, intr: Intrinsics = Intrinsics(), backend: str = "ray"):
        self.scene = scene
        self.model = scene.model
        self.data = mujoco.MjData(self.model)
        mujoco.mj_forward(self.model, self.data)
        self.intr = intr
        self.backend = backend
        self.cam = self.model.camera(CAMERA_NAME).id
        self.rays = pixel_rays(intr).reshape(-1, 3)
        self.rays_img = self.rays.reshape(intr.height, intr.width, 3).astype(np.float32)
        self.geomgroup = np.array([1, 1, 1, 0, 0, 0], dtype=np.uint8)
        self.is_object = np.zeros(self.model.ngeom + 1, bool)  # indexed by geom id + 1 (-1 = nothing hit)
        self.is_object[np.asarray(scene.object_geoms, int) + 1] = True
        self._gl = self._con = None
        if backend == "gl":
            m = self.model
            self._gl = mujoco.GLContext(intr.width, intr.height)
            self._gl.make_current()
            self._con = mujoco.MjrContext(m, mujoco.mjtFontScale.mjFONTSCALE_150.value)
            mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN.value, self._con)
            self._con.readDepthMap = mujoco.mjtDepthMap.mjDEPTH_ZEROFAR  # reversed Z, as mujoco.Renderer
            self._scn = mujoco.MjvScene(m, maxgeom=max(1000, 2 * m.ngeom))
            self._scn.flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = 1
            self._scn.flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = 1
            self._opt = mujoco.MjvOption()
            self._opt.geomgroup[:] = self.geomgroup
            self._vcam = mujoco.MjvCamera()
            self._vcam.type = mujoco.mjtCamera.mjCAMERA_FIXED
            self._vcam.fixedcamid = self.cam
            self._rect = mujoco.MjrRect(0, 0, intr.width, intr.height)
            self._rgb = np.empty((intr.height, intr.width, 3), np.uint8)
            self._zbuf = np.empty((intr.height, intr.width), np.float32)
            near = np.float32(m.vis.map.znear * m.stat.extent)
            far = np.float32(m.vis.map.zfar * m.stat.extent)
            c = -(far + near) / (far - near)  # mujoco.Renderer's reversed-Z perspective inverse, float32
            d = -(np.float32(2) * far * near) / (far - near)
            self._zc, self._zd = np.float32(-0.5) * c - np.float32(0.5), np.float32(-0.5) * d

    def close(self) -> None:
        """Free the GL context, with it current: MuJoCo frees its GL objects by id in whatever context is current, so
        freeing it from another camera's context (the garbage collector's doing) would break that camera."""
        if self._con is not None:
            self._gl.make_current()
            self._con.free()
            self._gl.free()
            self._con = self._gl = None

    def __del__(self) -> None:
        if getattr(self, "_con", None) is not None:
            try:
                self.close()
            except Exception:  # the GL library may be gone already at interpreter exit
                pass

    def __enter__(self) -> DepthCamera:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def set_state(self, qpos: np.ndarray) -> None:
        self.data.qpos[:] = qpos
        mujoco.mj_forward(self.model, self.data)

    def frame(self, eye: np.ndarray, target: np.ndarray, object_only: bool = False) -> Frame:
        """The ideal frame from `eye` looking at `target`.  `object_only` (GL): depth and geom ids are decoded only
        in the object's bounding box (+ 2 px), 0 and -1 elsewhere (`frame.info["window"]`): all a view needs."""
        rot = look_at(eye, target)
        if self.backend == "gl":
            return self._frame_gl(np.asarray(eye, float), rot, object_only)
        return self._frame_ray(np.asarray(eye, float), rot)

    def _frame_ray(self, eye: np.ndarray, rot: np.ndarray) -> Frame:
        n = len(self.rays)
        vec = self.rays @ rot.T
        geom = np.empty(n, np.int32)
        dist = np.empty(n)
        normal = np.empty((n, 3))
        mujoco.mj_multiRay(
            self.model, self.data, eye, vec.reshape(-1), self.geomgroup, 1, -1, geom, dist, normal.reshape(-1), n, 100.0
        )
        hit = geom >= 0
        z = np.where(hit, dist * -self.rays[:, 2], 0.0).astype(np.float32)  # Euclidean distance -> z-depth
        shape = (self.intr.height, self.intr.width)
        return Frame(z.reshape(shape), geom.reshape(shape), eye, rot, normal.reshape(shape + (3,)))

    def _pose_camera(self, eye: np.ndarray, rot: np.ndarray) -> None:
        m = self.model
        m.cam_pos[self.cam] = eye
        q = np.empty(4)
        mujoco.mju_mat2Quat(q, np.ascontiguousarray(rot, dtype=float).reshape(9))
        m.cam_quat[self.cam] = q
        mujoco.mj_camlight(m, self.data)  # the moved camera's world pose (bodies are already placed by set_state)

    def _frame_gl(self, eye: np.ndarray, rot: np.ndarray, object_only: bool = False) -> Frame:
        """One render pass with MuJoCo's segmentation colours: depth buffer and segment ids read back together."""
        m, d = self.model, self.data
        self._pose_camera(eye, rot)
        scn = self._scn
        mujoco.mjv_updateScene(m, d, self._opt, None, self._vcam, mujoco.mjtCatBit.mjCAT_ALL.value, scn)
        self._gl.make_current()
        mujoco.mjr_render(self._rect, scn, self._con)
        mujoco.mjr_readPixels(self._rgb, self._zbuf, self._rect, self._con)
        lut = np.full(256 if scn.ngeom < 255 else scn.ngeom + 2, -1, np.int32)  # segment id + 1 -> geom id
        geom_type = int(mujoco.mjtObj.mjOBJ_GEOM)
        for g in scn.geoms[: scn.ngeom]:
            if g.segid >= 0 and g.objtype == geom_type:
                lut[g.segid + 1] = g.objid
        rgb = self._rgb[::-1]  # OpenGL rows run bottom-up
        if scn.ngeom < 255:
            seg = rgb[..., 0]
        else:
            seg = (
                rgb[..., 0].astype(np.int64)
                | (rgb[..., 1].astype(np.int64) << 8)
                | (rgb[..., 2].astype(np.int64) << 16)
            )
        seen = self.is_object[lut + 1][seg]
        zbuf = self._zbuf[::-1]
        info: dict[str, Any] = {"object": seen}
        if object_only:
            depth = np.zeros(seg.shape, np.float32)
            geom = np.full(seg.shape, -1, np.int32)
            if seen.any():
                win = info["window"] = mask_bbox(seen, pad=2)
                geom[win] = lut[seg[win]]
                with np.errstate(invalid="ignore", divide="ignore"):
                    depth[win] = np.where(geom[win] >= 0, self._zd / (zbuf[win] + self._zc), 0.0)
        else:
            geom = lut[seg]
            with np.errstate(invalid="ignore", divide="ignore"):
                depth = self._zd / (zbuf + self._zc)
            depth[geom < 0] = 0.0
        return Frame(depth, geom, eye, rot, None, info)

    def object_pixels(self, frame: Frame) -> np.ndarray:
        """Pixels whose (ideal) ray hits the object."""
        seen = frame.info.get("object")
        return seen if seen is not None else self.is_object[frame.geom + 1]

    # ------------------------------------------------------------------------------------------
    def points(self, frame: Frame, depth: np.ndarray | None = None) -> np.ndarray:
        """(H, W, 3) world points of a depth map (NaN where invalid)."""
        z = frame.depth if depth is None else depth
        rays = self.rays.reshape(self.intr.height, self.intr.width, 3)
        p_cam = rays * (z / -rays[..., 2])[..., None]
        p = frame.eye + p_cam @ frame.rot.T
        p[z <= 0] = np.nan
        return p

    def noisy(
        self,
        frame: Frame,
        rng: NoiseFields | np.random.Generator,
        noise: NoiseModel = NoiseModel(),
        region: np.ndarray | None = None,
    ) -> np.ndarray:
        """The frame's depth through the Kinect-style noise model (0 = no reading), float32: `noisy_depth` of
        `pipeline.sim.depth_noise` (`rng`: the frame's `NoiseFields` or a generator to draw them from; `region`: the
        pixels to simulate, default every pixel)."""
        return noisy_depth(self, frame, rng, noise, region)

    def projector_depth(self, eye: np.ndarray, rot: np.ndarray, rows: slice, cols: slice) -> np.ndarray:
        """Ideal z-depth (m; inf where nothing is hit) seen by a camera of these intrinsics at (eye, rot) over the
        pixel window (rows, cols): the projector's shadow map.  GL renders only the window (an off-centre frustum
        into a viewport of its size); the ray path casts the window's pixel rays."""
        h, w = rows.stop - rows.start, cols.stop - cols.start
        if self.backend != "gl":
            rays = self.rays_img[rows, cols].reshape(-1, 3).astype(np.float64)
            n = len(rays)
            geom = np.empty(n, np.int32)
            dist = np.empty(n)
            vec = (rays @ rot.T).reshape(-1)
            mujoco.mj_multiRay(self.model, self.data, eye, vec, self.geomgroup, 1, -1, geom, dist, None, n, 100.0)
            return np.where(geom >= 0, dist * -rays[:, 2], np.inf).reshape(h, w).astype(np.float32)
        m, d, scn = self.model, self.data, self._scn
        self._pose_camera(eye, rot)
        mujoco.mjv_updateScene(m, d, self._opt, None, self._vcam, mujoco.mjtCatBit.mjCAT_ALL.value, scn)
        W, H = self.intr.width, self.intr.height
        for glc in scn.camera:  # both eyes: mono rendering averages them
            k = glc.frustum_near / self.intr.f  # near-plane metres per pixel
            glc.frustum_center = ((cols.start + cols.stop) / 2 - W / 2) * k  # left/right follow the viewport aspect
            glc.frustum_bottom, glc.frustum_top = (H / 2 - rows.stop) * k, (H / 2 - rows.start) * k
        self._gl.make_current()
        rect = mujoco.MjrRect(0, 0, w, h)
        mujoco.mjr_render(rect, scn, self._con)
        buf = np.empty((h, w), np.float32)
        mujoco.mjr_readPixels(None, buf, rect, self._con)
        with np.errstate(invalid="ignore", divide="ignore"):
            z = self._zd / (buf[::-1] + self._zc)
        z[~(buf[::-1] > 0)] = np.inf  # reversed Z: 0 is the far plane, nothing there
        return z


def image_normals(pts: np.ndarray) -> np.ndarray:
    """Unit normals (H, W, 3) of an organised point map by central differences (NaN at borders/holes)."""
    dx = np.full_like(pts, np.nan)
    dy = np.full_like(pts, np.nan)
    dx[:, 1:-1] = pts[:, 2:] - pts[:, :-2]
    dy[1:-1] = pts[2:] - pts[:-2]
    n = np.cross(dx, dy)
    with np.errstate(invalid="ignore", divide="ignore"):
        return n / np.linalg.norm(n, axis=-1, keepdims=True)


def pca_normals(points: np.ndarray, eye: np.ndarray, k: int = 16) -> np.ndarray:
    """Normals by PCA over the k nearest neighbours (batched eigh), oriented towards the sensor at `eye`."""
    from scipy.spatial import cKDTree

    n = len(points)
    if n < 3:
        return np.zeros((n, 3))
    k = min(k, n)
    _, nb = cKDTree(points).query(points, k=k)
    nbp = points[nb]
    centred = nbp - nbp.mean(axis=1, keepdims=True)
    cov = np.einsum("nki,nkj->nij", centred, centred)
    _, vecs = np.linalg.eigh(cov)
    normals = vecs[:, :, 0]
    flip = np.sum(normals * (eye - points), axis=1) < 0
    normals[flip] *= -1
    return normals


def object_mask(cam: DepthCamera, frame: Frame, depth: np.ndarray) -> np.ndarray:
    """Pixels with a reading whose ray hit the object (segmentation from the table and the cup)."""
    return (depth > 0) & cam.object_pixels(frame)


def object_cloud(
    cam: DepthCamera,
    frame: Frame,
    depth: np.ndarray,
    rng: NoiseFields | np.random.Generator | np.ndarray,
    noise: NoiseModel = NoiseModel(),
    k: int = 16,
) -> dict[str, np.ndarray]:
    """Segmented object cloud (world frame) with normals, after the calibration shift of Figure 5.9.

    The shift: the frame's `NoiseFields.shift`, a given 3-vector, or (a generator) one drawn here."""
    mask = object_mask(cam, frame, depth)
    rows, cols = np.nonzero(mask)
    rays = cam.rays_img[rows, cols].astype(np.float64)
    z = depth[rows, cols].astype(np.float64)
    p = frame.eye + (rays * (z / -rays[:, 2])[:, None]) @ frame.rot.T
    if isinstance(rng, NoiseFields):
        shift = np.asarray(rng.shift, float)
    elif isinstance(rng, np.random.Generator):
        shift = calibration_shift(rng, noise.calibration_sigma) if noise.enabled else np.zeros(3)
    else:
        shift = np.asarray(rng, float)
    p = p + shift
    normals = pca_normals(p, frame.eye, k)
    return {"points": p.astype(np.float32), "normals": normals.astype(np.float32), "shift": shift, "mask": mask}


@dataclass
class View:
    """One full view as the render_views stage stores it: ideal frame, noisy object depth, object mask, image."""

    frame: Frame
    depth: np.ndarray  # noisy depth of the object's pixels (0 elsewhere), float32
    mask: np.ndarray  # object pixels with a reading
    image: np.ndarray  # colourised (S, S, 3) uint8
    object_pixels: int  # pixels whose ideal ray hits the object


def full_view(
    cam: DepthCamera,
    eye: np.ndarray,
    target: np.ndarray,
    fields: NoiseFields | np.random.Generator,
    noise: NoiseModel = NoiseModel(),
    size: int = 224,
    crop: int = 460,
    depth_range: tuple[float, float] = (0.3, 1.2),
) -> View:
    """Depth and segmentation (one frame), the noise model on the object's pixels, the colourised image: what one
    view of a scene costs (benchmarks/bench_camera.py times this against the bare depth render)."""
    frame = cam.frame(eye, target, object_only=True)
    seen = cam.object_pixels(frame)
    depth = cam.noisy(frame, fields, noise, region=seen)
    mask = depth > 0  # only object pixels carry readings
    return View(frame, depth, mask, colourise(depth, mask, cam.intr.f, size, crop, depth_range), int(seen.sum()))


def view_poses(row: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """(V, 3) eyes and (V, 3) targets of a scene row's cameras."""
    eye = camera_eye(row["cam_azimuth"], row["cam_elevation"], row["cam_distance"])
    return np.asarray(eye), np.asarray([list(t) for t in row["cam_target"]], float)
