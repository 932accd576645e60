"""The simulated depth sensor (thesis Sections 5.3 and 5.4, Figures 5.4, 5.8 and 5.9).

Over 500 lines on purpose: one sensor model end to end (two depth paths, the noise model that must treat both alike,
cloud extraction, the colourised image), whose parts share the frame and intrinsics; the colourised image is the
seam to split along when it grows.

A Carmine 1.09-like camera: 640 x 480 pixels, about 58 x 45 degrees field of view (square pixels, fx = fy = 579).
Depth comes from one of two paths that agree within 1 mm on shared pixels (tests/sim/test_camera.py):

- `gl`: MuJoCo's offscreen renderer (`MUJOCO_GL=egl`: Mesa's software EGL works without a GPU; or `osmesa`), one
  render pass whose depth buffer and segmentation colours are read back together (`mjr_render` + `mjr_readPixels`
  with MuJoCo's segmentation flags);
- `ray`: one `mujoco.mj_multiRay` call through every pixel centre (no OpenGL at all).

The noise model imitates the Kinect-style simulator the thesis adapted (Blensor, Section 5.4): a projector offset by
a baseline from the camera casts a second set of rays, and points it cannot see are lost (projector shadow); pixels
seen at grazing angles drop out with a probability rising with the angle; depth gets Gaussian noise growing with
depth squared (axial noise of structured-light sensors); depth is quantised in disparity (1/8 pixel steps over the
baseline).  Then, as in Figure 5.9, one calibration-error vector drawn from N(0, sigma = 0.4 cm) per axis shifts
every point of the cloud.  Object points are segmented from the table by the hit geom, normals come from PCA over
neighbours oriented towards the sensor, and the colourised image of Section 5.3 (depth, mean curvature, Gaussian
curvature; middle 460 x 460 crop resized to 224 x 224) is computed from the noisy depth.

Backend independence: the noise model consumes the same random numbers whichever path made the ideal frame.  Per
frame `noise_fields` draws two full-size uniform fields (dropout, axial) and the calibration shift, whatever the
masks, and every step after the ideal depth is shared: incidence angles by central differences of the ideal point
map, shadows by rays from the projector (`mj_multiRay`, which needs no OpenGL).  What differs between the paths is
only the ideal frame: the GL depth buffer's precision (float32 reversed-Z, about 1e-7 relative) and rasterisation
versus exact ray hits on silhouette pixels; these move a few pixels across a dropout or quantisation threshold.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np

from pipeline.core.transforms import look_at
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


@dataclass(frozen=True)
class NoiseModel:
    """Kinect-style noise (config `sim.camera.noise`).  `enabled=False` gives the ideal sensor."""

    enabled: bool = True
    baseline: float = 0.075  # projector-camera offset along the image x axis, m (Kinect/Carmine: 7.5 cm)
    disparity_step: float = 0.125  # px (1/8 sub-pixel disparity)
    sigma_base: float = 0.0012  # axial noise sigma(z) = base + quad * (z - 0.4)^2, m (structured light)
    sigma_quad: float = 0.0019
    grazing_start_deg: float = 70.0  # dropout probability rises linearly from 0 here ...
    grazing_full_deg: float = 85.0  # ... to 1 here
    shadow: bool = True
    min_range: float = 0.35  # Carmine 1.09 near range, m
    max_range: float = 3.5
    calibration_sigma: float = 0.004  # Figure 5.9: one N(0, sigma) shift vector per cloud, m

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any]) -> NoiseModel:
        return cls(**{k: v for k, v in cfg.items() if k in cls.__dataclass_fields__})

    def sigma(self, z: np.ndarray) -> np.ndarray:
        return self.sigma_base + self.sigma_quad * (z - 0.4) ** 2

    def quantum(self, z: np.ndarray, f: float) -> np.ndarray:
        """Depth step of one disparity quantum at depth z."""
        return z * z * self.disparity_step / (f * self.baseline)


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


@dataclass(frozen=True)
class NoiseFields:
    """The random numbers the noise model uses for one frame: one 64-bit draw per pixel over the whole image and the
    calibration shift.  Always drawn in full, so one seed gives the same draws whichever backend made the frame and
    whichever pixels turn out to matter.  A pixel's 64 bits give two independent 24-bit uniforms: the top 24 decide
    its grazing dropout, the next 24 its axial noise (a N(0, 1) value by the inverse normal CDF)."""

    bits: np.ndarray  # (H, W) uint64
    shift: np.ndarray  # (3,) Figure 5.9 calibration shift, m (zero when the noise model is off)

    def dropout(self, index) -> np.ndarray:
        """U[0, 1) values at `index` (a pixel drops when this is below its dropout probability)."""
        return (self.bits[index] >> np.uint64(40)).astype(np.float64) * 2.0**-24

    def axial(self, index) -> np.ndarray:
        """N(0, 1) values at `index` (|x| < 5.4)."""
        from scipy.special import ndtri

        u = ((self.bits[index] >> np.uint64(16)) & np.uint64(0xFFFFFF)).astype(np.float64)
        return ndtri((u + 0.5) * 2.0**-24)


def noise_fields(rng: np.random.Generator, shape: tuple[int, int], noise: NoiseModel = NoiseModel()) -> NoiseFields:
    """One frame's random numbers: H x W raw 64-bit draws of the generator, then the 3-vector shift (always drawn)."""
    bits = rng.bit_generator.random_raw(int(shape[0]) * int(shape[1])).reshape(shape)
    shift = calibration_shift(rng, noise.calibration_sigma)
    return NoiseFields(bits, shift if noise.enabled else np.zeros(3))


def as_fields(src: NoiseFields | np.random.Generator, shape: tuple[int, int], noise: NoiseModel) -> NoiseFields:
    return src if isinstance(src, NoiseFields) else noise_fields(src, shape, noise)


def _bbox(mask: np.ndarray, pad: int = 1) -> tuple[slice, slice]:
    """The rows and columns of a mask's bounding box, grown by `pad` (clamped to the image)."""
    rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    h, w = mask.shape
    return (
        slice(max(int(rows[0]) - pad, 0), min(int(rows[-1]) + pad + 1, h)),
        slice(max(int(cols[0]) - pad, 0), min(int(cols[-1]) + pad + 1, w)),
    )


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
                win = info["window"] = _bbox(seen, pad=2)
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
        """The frame's depth through the Kinect-style noise model (0 = no reading), float32.

        `rng`: the frame's `NoiseFields`, or a generator to draw them from.  `region`: the pixels to simulate (the
        stages pass the object's: nothing else of a frame is used); outside it the result reads 0.  Default: every
        pixel.  Work is confined to the region's bounding box, so an object view costs a fraction of a full frame."""
        z_ideal = frame.depth
        out = np.zeros(z_ideal.shape, np.float32)
        valid = z_ideal > 0
        sel = valid if region is None else valid & region
        if not noise.enabled:
            out[sel] = z_ideal[sel]
            return out
        fields = as_fields(rng, z_ideal.shape, noise)
        if not sel.any():
            return out
        win = _bbox(sel)
        zw, keep = z_ideal[win], sel[win].copy()
        rays = self.rays_img[win]
        with np.errstate(invalid="ignore", divide="ignore"):
            pc = rays * (zw / -rays[..., 2])[..., None]  # camera-frame points of the ideal depth
        pc[zw <= 0] = np.nan
        normals = surface_normals(pc)  # central differences of the ideal point map, for both backends
        # Projector shadow: a point the projector cannot see gets no pattern, so no depth.  Facing away from the
        # projector (attached shadow) is read off the normal; being hidden behind something (cast shadow) by
        # shadow mapping: the depth the projector sees over the points' window (`projector_depth`: a GL render
        # or rays, by backend), compared with each point's own.
        if noise.shadow:
            cand = keep if region is not None else keep & self._shadow_window(frame, valid, noise)[win]
            proj_c = np.array([noise.baseline, 0.0, 0.0], np.float32)  # the projector in the camera frame
            attached = cand & (np.einsum("hwi,hwi->hw", normals, proj_c - pc) < 0)
            keep &= ~attached
            idx = np.flatnonzero(cand & ~attached)
            if len(idx):
                keep.reshape(-1)[idx[self._cast_shadow(frame, pc.reshape(-1, 3)[idx], noise.baseline)]] = False
        # Grazing-angle dropouts: incidence angle between the viewing ray and the surface.
        cos = np.abs(np.einsum("hwi,hwi->hw", normals, rays))
        cos_start = math.cos(math.radians(noise.grazing_start_deg))
        at_risk = keep & (cos < cos_start)
        if at_risk.any():
            ang = np.degrees(np.arccos(np.clip(cos[at_risk], 0, 1)))
            span = noise.grazing_full_deg - noise.grazing_start_deg
            p_drop = np.clip((ang - noise.grazing_start_deg) / span, 0, 1)
            keep[at_risk] = ~(fields.dropout(win)[at_risk] < p_drop)
        # Axial noise, then disparity quantisation and the sensor's range.
        z = zw[keep].astype(np.float64)
        z = z + fields.axial(win)[keep] * noise.sigma(z)
        fb = self.intr.f * noise.baseline
        disp = np.round(fb / np.maximum(z, 1e-9) / noise.disparity_step) * noise.disparity_step
        z = np.where(disp > 0, fb / np.maximum(disp, 1e-9), 0.0)
        z[(z < noise.min_range) | (z > noise.max_range)] = 0.0
        block = out[win]
        block[keep] = z
        return out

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

    def _cast_shadow(self, frame: Frame, pc: np.ndarray, baseline: float) -> np.ndarray:
        """(N,) camera-frame points (N, 3) hidden from the projector (at +baseline along the image x axis, same
        orientation: image rows are epipolar lines) behind something nearer: farther than the projector's shadow
        map at their projector pixel by more than 4 mm + 1 % of depth (the map samples pixel centres)."""
        z = -pc[:, 2].astype(np.float64)
        f, cx, cy = self.intr.f, self.intr.cx, self.intr.cy
        u = np.rint(f * (pc[:, 0] - baseline) / z + cx).astype(int)
        v = np.rint(-f * pc[:, 1] / z + cy).astype(int)
        inside = (u >= 0) & (u < self.intr.width) & (v >= 0) & (v < self.intr.height)
        out = np.zeros(len(pc), bool)  # outside the projector's image counts as lit: its field is wider
        if not inside.any():
            return out
        ui, vi = u[inside], v[inside]
        rows, cols = slice(int(vi.min()), int(vi.max()) + 1), slice(int(ui.min()), int(ui.max()) + 1)
        seen = self.projector_depth(frame.eye + frame.rot[:, 0] * baseline, frame.rot, rows, cols)
        zi = z[inside]
        out[inside] = zi > seen[vi - rows.start, ui - cols.start] + 0.004 + 0.01 * zi
        return out

    def _occluder_spheres(self) -> list[tuple[int, np.ndarray, float]]:
        """(geom, centre, radius): a bounding sphere per geom that can cast a shadow (any visible, colliding geom but
        the table's, the lowest surface)."""
        m, d = self.model, self.data
        out = []
        for g in range(m.ngeom):
            if g == self.scene.table_geom or not self.geomgroup[min(int(m.geom_group[g]), 5)]:
                continue
            if not (m.geom_contype[g] or m.geom_conaffinity[g]):
                continue
            out.append((g, d.geom_xpos[g].copy(), float(m.geom_rbound[g])))
        return out

    def _shadow_window(self, frame: Frame, valid: np.ndarray, noise: NoiseModel) -> np.ndarray:
        """Pixels that can lie in a projector shadow: the rows of non-table hits, columns within the largest
        disparity (f b / min range) of them (with a horizontal baseline a shadow lies on its occluder's rows)."""
        occ = valid & (frame.geom != self.scene.table_geom)
        win = np.zeros(valid.shape, bool)
        if not occ.any():
            return win
        rows, cols = _bbox(occ, 0)
        reach = int(np.ceil(self.intr.f * noise.baseline / max(noise.min_range, 0.05))) + 2
        win[max(rows.start - 1, 0) : rows.stop + 1, max(cols.start - reach, 0) : cols.stop + reach] = True
        return win

    def _shadowed_points(self, pts: np.ndarray, proj: np.ndarray, own: np.ndarray | None = None) -> np.ndarray:
        """(N,) whether something blocks the projector's ray to each world point (N, 3).  Rays are cast only where
        the segment passes through the bounding sphere of a geom other than the point's own (`own`, its hit geom;
        a convex geom cannot block the way to its own lit side: the caller tests facing separately)."""
        out = np.zeros(len(pts), bool)
        self.last_shadow_rays = 0
        spheres = self._occluder_spheres()
        if not spheres or not len(pts):
            return out
        own = np.full(len(pts), -2) if own is None else np.asarray(own)
        seg = pts - proj
        length = np.linalg.norm(seg, axis=1)
        u = seg / length[:, None]
        near = np.zeros(len(pts), bool)
        for g, c, rad in spheres:  # segment-sphere distance test, vectorised over points
            oc = c - proj
            t = np.clip(u @ oc, 0, length)
            behind = length > np.linalg.norm(oc) - rad  # points in front of the occluder stay lit
            closest = u * t[:, None] - oc
            near |= behind & (own != g) & (np.einsum("ij,ij->i", closest, closest) < (rad + 1e-3) ** 2)
        sel = np.flatnonzero(near)
        self.last_shadow_rays = len(sel)
        if len(sel) == 0:
            return out
        geom = np.empty(len(sel), np.int32)
        dist = np.empty(len(sel))
        mujoco.mj_multiRay(
            self.model, self.data, proj, u[sel].reshape(-1).copy(), self.geomgroup, 1, -1, geom, dist, None,
            len(sel), 100.0,
        )  # fmt: skip
        out[sel] = (geom >= 0) & (dist < length[sel] - 2e-3)
        return out

    def _shadowed(self, pts: np.ndarray, valid: np.ndarray, proj: np.ndarray, rot: np.ndarray | None = None):
        """(H, W) exact projector shadow of a world point map (H, W, 3) over its `valid` pixels, one ray per point
        near an occluder: the reference the noise model's shadow map is tested against (it is too slow for views of
        many-part meshes: a few microseconds per ray and mesh)."""
        out = np.zeros(valid.shape, bool)
        idx = np.flatnonzero(valid.reshape(-1))
        out.reshape(-1)[idx[self._shadowed_points(pts.reshape(-1, 3)[idx], proj)]] = True
        return out


def surface_normals(pc: np.ndarray) -> np.ndarray:
    """Unit normals (H, W, 3) of a camera-frame point map `pc` (H, W, 3; NaN at holes) by central differences,
    oriented towards the camera (the camera looks along -z); zero on the border and next to holes, where there is
    no local plane."""
    dx = pc[1:-1, 2:] - pc[1:-1, :-2]
    dy = pc[2:, 1:-1] - pc[:-2, 1:-1]
    n = np.empty(pc.shape, np.float32)
    n[0], n[-1], n[:, 0], n[:, -1] = 0, 0, 0, 0
    inner = n[1:-1, 1:-1]
    inner[..., 0] = dx[..., 1] * dy[..., 2] - dx[..., 2] * dy[..., 1]
    inner[..., 1] = dx[..., 2] * dy[..., 0] - dx[..., 0] * dy[..., 2]
    inner[..., 2] = dx[..., 0] * dy[..., 1] - dx[..., 1] * dy[..., 0]
    with np.errstate(invalid="ignore", divide="ignore"):
        norm = np.sqrt(np.einsum("hwi,hwi->hw", inner, inner))
        # towards the camera: the normal's side of the surface that the point's viewing ray (along pc) comes from
        sign = np.where(np.einsum("hwi,hwi->hw", inner, pc[1:-1, 1:-1]) > 0, -1.0, 1.0)
        inner *= (sign / norm)[..., None]
    np.nan_to_num(n, copy=False, nan=0.0, posinf=0.0, neginf=0.0)
    return n


def incidence_cos(pc: np.ndarray, rays: np.ndarray) -> np.ndarray:
    """|cos| of the angle between viewing rays (H, W, 3) and the surface normals of the camera-frame point map
    `pc` (`surface_normals`).  0 at borders and next to holes (NaN points), which therefore drop out, as edge pixels
    of a structured-light sensor do."""
    return np.abs(np.einsum("hwi,hwi->hw", surface_normals(pc), rays)).astype(np.float32)


def image_normals(pts: np.ndarray) -> np.ndarray:
    """Unit normals (H, W, 3) of an organised point map by central differences (NaN at borders/holes)."""
    dx = np.full_like(pts, np.nan)
    dy = np.full_like(pts, np.nan)
    dx[:, 1:-1] = pts[:, 2:] - pts[:, :-2]
    dy[1:-1] = pts[2:] - pts[:-2]
    n = np.cross(dx, dy)
    with np.errstate(invalid="ignore", divide="ignore"):
        return n / np.linalg.norm(n, axis=-1, keepdims=True)


def calibration_shift(rng: np.random.Generator, sigma: float = 0.004) -> np.ndarray:
    """Figure 5.9: one noise vector <dx, dy, dz>, each N(0, sigma), added to every point of a cloud."""
    return rng.normal(0.0, sigma, 3)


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


# ----------------------------------------------------------------------------------------------
# Colourised image (Section 5.3, Figure 5.4)
# ----------------------------------------------------------------------------------------------
def curvatures(depth: np.ndarray, f: float, smooth_px: float = 2.0) -> tuple[np.ndarray, np.ndarray]:
    """Mean and Gaussian curvature (1/m, 1/m^2) of the depth surface z(x, y), x = u z / f, by finite differences
    of a Gaussian-smoothed depth map (holes filled from their neighbourhood first)."""
    import cv2

    valid = depth > 0
    z = depth.astype(np.float32).copy()
    if valid.any() and not valid.all():
        z[~valid] = np.float32(np.median(depth[valid]))
    if smooth_px > 0:
        z = cv2.GaussianBlur(z, (0, 0), smooth_px)
    z = z.astype(float)
    scale = f / np.maximum(z, 1e-6)  # pixels per metre at that depth
    zv, zu = np.gradient(z)
    zx, zy = zu * scale, zv * scale
    zuu = np.gradient(zu, axis=1)
    zvv = np.gradient(zv, axis=0)
    zuv = np.gradient(zu, axis=0)
    zxx, zyy, zxy = zuu * scale**2, zvv * scale**2, zuv * scale**2
    g = 1 + zx**2 + zy**2
    k_gauss = (zxx * zyy - zxy**2) / g**2
    k_mean = ((1 + zx**2) * zyy - 2 * zx * zy * zxy + (1 + zy**2) * zxx) / (2 * g**1.5)
    return k_mean, k_gauss


def colourise(
    depth: np.ndarray,
    mask: np.ndarray | None,
    f: float,
    size: int = 224,
    crop: int = 460,
    depth_range: tuple[float, float] = (0.3, 1.2),
    mean_scale: float = 30.0,
    gauss_scale: float = 900.0,
    smooth_px: float = 1.0,
) -> np.ndarray:
    """Section 5.3's 3-channel image: crop the middle `crop` x `crop` of the depth image and downsample it to
    `size` x `size` (holes and background excluded from the averaging), then add mean and Gaussian curvature of
    the object's surface computed on that image.  Channels mapped to uint8: depth (near = bright, over
    `depth_range`), 0.5 + 0.5 tanh(H / mean_scale), 0.5 + 0.5 tanh(K / gauss_scale).  Outside `mask` (the
    object) every channel is 0."""
    import cv2

    h, w = depth.shape
    top, left = (h - crop) // 2, (w - crop) // 2
    d = depth[top : top + crop, left : left + crop]
    keep = d > 0 if mask is None else mask[top : top + crop, left : left + crop] & (d > 0)
    dk = np.empty((crop, crop, 2), np.float32)  # depth and coverage, resized together
    dk[..., 0] = np.where(keep, d, 0)
    dk[..., 1] = keep
    small = cv2.resize(dk, (size, size), interpolation=cv2.INTER_AREA)
    inside = small[..., 1] > 0.5
    img = np.zeros((size, size, 3), np.uint8)
    if not inside.any():
        return img
    # Curvature where it is kept: the object's bounding box with a margin wider than the smoothing kernel and the
    # two finite differences (outside the object the map is the constant hole fill, so this equals the whole image).
    win = _bbox(inside, pad=int(math.ceil(4 * smooth_px)) + 6)
    z = np.where(inside[win], small[win][..., 0] / np.maximum(small[win][..., 1], 1e-6), 0.0)
    h_mean, k_gauss = curvatures(z, f * size / crop, smooth_px)
    ins = inside[win]
    zi = z[ins]
    c0 = 1 - np.clip((zi - depth_range[0]) / (depth_range[1] - depth_range[0]), 0, 1)
    c1 = 0.5 + 0.5 * np.tanh(h_mean[ins] / mean_scale)
    c2 = 0.5 + 0.5 * np.tanh(k_gauss[ins] / gauss_scale)
    block = img[win]
    block[ins] = np.clip(np.round(np.stack([c0, c1, c2], -1) * 255), 0, 255).astype(np.uint8)
    return img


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
