"""The simulated depth sensor (thesis Sections 5.3 and 5.4, Figures 5.4, 5.8 and 5.9).

A Carmine 1.09-like camera: 640 x 480 pixels, about 58 x 45 degrees field of view (square pixels, fx = fy = 579).
Depth comes from one of two paths that agree within 1 mm on shared pixels (tests/test_camera.py):

- `gl`: MuJoCo's offscreen renderer (depth buffer, plus a segmentation pass), with `MUJOCO_GL=egl` (Mesa's
  software EGL works without a GPU) or `osmesa`;
- `ray`: one `mujoco.mj_multiRay` call through every pixel centre (no OpenGL at all), which also gives the
  hit geom (segmentation) and the surface normal.

The noise model imitates the Kinect-style simulator the thesis adapted (Blensor, Section 5.4): a projector offset by
a baseline from the camera casts a second set of rays, and points it cannot see are lost (projector shadow); pixels
seen at grazing angles drop out with a probability rising with the angle; depth gets Gaussian noise growing with
depth squared (axial noise of structured-light sensors); depth is quantised in disparity (1/8 pixel steps over the
baseline).  Then, as in Figure 5.9, one calibration-error vector drawn from N(0, sigma = 0.4 cm) per axis shifts
every point of the cloud.  Object points are segmented from the table by the hit geom, normals come from PCA over
neighbours oriented towards the sensor, and the colourised image of Section 5.3 (depth, mean curvature, Gaussian
curvature; middle 460 x 460 crop resized to 224 x 224) is computed from the noisy depth.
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
        self.geomgroup = np.array([1, 1, 1, 0, 0, 0], dtype=np.uint8)
        self._renderer = None
        if backend == "gl":
            self._renderer = mujoco.Renderer(self.model, intr.height, intr.width)
            self._opt = mujoco.MjvOption()
            self._opt.geomgroup[:] = self.geomgroup

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __enter__(self) -> DepthCamera:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def set_state(self, qpos: np.ndarray) -> None:
        self.data.qpos[:] = qpos
        mujoco.mj_forward(self.model, self.data)

    def frame(self, eye: np.ndarray, target: np.ndarray) -> Frame:
        rot = look_at(eye, target)
        if self.backend == "gl":
            return self._frame_gl(np.asarray(eye, float), rot)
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
        z = np.where(hit, dist * -self.rays[:, 2], 0.0)  # Euclidean distance -> z-depth
        shape = (self.intr.height, self.intr.width)
        return Frame(z.reshape(shape), geom.reshape(shape), eye, rot, normal.reshape(shape + (3,)))

    def _gl_depth(self, eye: np.ndarray, rot: np.ndarray) -> np.ndarray:
        """Place the camera at (eye, rot), update the scene and render its depth buffer (metres)."""
        m, d, r = self.model, self.data, self._renderer
        m.cam_pos[self.cam] = eye
        q = np.empty(4)
        mujoco.mju_mat2Quat(q, np.ascontiguousarray(rot, dtype=float).reshape(9))
        m.cam_quat[self.cam] = q
        mujoco.mj_kinematics(m, d)
        mujoco.mj_camlight(m, d)
        r.update_scene(d, camera=self.cam, scene_option=self._opt)
        r.enable_depth_rendering()
        depth = r.render().astype(float)
        r.disable_depth_rendering()
        return depth

    def _frame_gl(self, eye: np.ndarray, rot: np.ndarray) -> Frame:
        r = self._renderer
        depth = self._gl_depth(eye, rot)
        r.enable_segmentation_rendering()
        seg = r.render()
        r.disable_segmentation_rendering()
        geom = np.where(seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM), seg[..., 0], -1).astype(np.int32)
        depth = np.where(geom >= 0, depth, 0.0)
        return Frame(depth, geom, eye, rot, None)

    # ------------------------------------------------------------------------------------------
    def points(self, frame: Frame, depth: np.ndarray | None = None) -> np.ndarray:
        """(H, W, 3) world points of a depth map (NaN where invalid)."""
        z = frame.depth if depth is None else depth
        rays = self.rays.reshape(self.intr.height, self.intr.width, 3)
        p_cam = rays * (z / -rays[..., 2])[..., None]
        p = frame.eye + p_cam @ frame.rot.T
        p[z <= 0] = np.nan
        return p

    def noisy(self, frame: Frame, rng: np.random.Generator, noise: NoiseModel = NoiseModel()) -> np.ndarray:
        """The frame's depth through the Kinect-style noise model (0 = no reading)."""
        z = frame.depth.copy()
        if not noise.enabled:
            return z
        valid = z > 0
        rays = self.rays.reshape(self.intr.height, self.intr.width, 3).astype(np.float32)
        pc = rays * (z / -rays[..., 2]).astype(np.float32)[..., None]  # camera-frame points
        pc[~valid] = np.nan
        # Projector shadow: a second ray from the projector; a point it cannot see gets no pattern, so no depth.
        # With a horizontal baseline a shadow lies on the rows of its occluder, within the largest disparity.
        if noise.shadow:
            cand = valid & self._shadow_window(frame, valid, noise)
            if cand.any():
                proj = frame.eye + frame.rot[:, 0] * noise.baseline
                if self.backend == "gl":
                    z[self._shadowed_gl(pc, cand, proj, frame.rot, noise.baseline)] = 0.0
                else:
                    world = np.full(pc.shape, np.nan)
                    world[cand] = frame.eye + pc[cand].astype(float) @ frame.rot.T
                    z[self._shadowed(world, cand, proj, frame.rot)] = 0.0
        # Grazing-angle dropouts: incidence angle between the viewing ray and the surface normal.
        if frame.normals is not None:
            cos = np.abs(np.einsum("hwi,hwi->hw", frame.normals, rays.astype(float) @ frame.rot.T))
        else:
            cos = incidence_cos(pc, rays)
        ang = np.degrees(np.arccos(np.clip(cos, 0, 1)))
        p_drop = np.clip((ang - noise.grazing_start_deg) / (noise.grazing_full_deg - noise.grazing_start_deg), 0, 1)
        drop = p_drop > 0
        z[drop] = np.where(rng.random(int(drop.sum())) < p_drop[drop], 0.0, z[drop])
        # Axial noise, then disparity quantisation.
        ok = z > 0
        z[ok] += rng.normal(0, 1, ok.sum()) * noise.sigma(z[ok])
        f = self.intr.f
        disp = f * noise.baseline / np.where(ok, z, 1.0)
        disp = np.round(disp / noise.disparity_step) * noise.disparity_step
        z = np.where(ok, f * noise.baseline / np.maximum(disp, 1e-9), 0.0)
        z[(z < noise.min_range) | (z > noise.max_range)] = 0.0
        return z

    def _occluder_spheres(self) -> list[tuple[np.ndarray, float]]:
        """One bounding sphere per body other than the table's (the object; the cup): what can cast a shadow."""
        m, d = self.model, self.data
        groups = {}
        for g in range(m.ngeom):
            if g == self.scene.table_geom or not self.geomgroup[min(int(m.geom_group[g]), 5)]:
                continue
            if not (m.geom_contype[g] or m.geom_conaffinity[g]):
                continue
            groups.setdefault(int(m.geom_bodyid[g]), []).append(g)
        return [_bounding_sphere(d.geom_xpos[gs], m.geom_rbound[gs]) for gs in groups.values()]

    def _shadow_window(self, frame: Frame, valid: np.ndarray, noise: NoiseModel) -> np.ndarray:
        """Pixels that can lie in a projector shadow: the rows of non-table hits, columns within the largest
        disparity (f b / min range) of them."""
        occ = valid & (frame.geom != self.scene.table_geom)
        win = np.zeros(valid.shape, bool)
        if not occ.any():
            return win
        rows, cols = np.nonzero(occ)
        reach = int(np.ceil(self.intr.f * noise.baseline / max(noise.min_range, 0.05))) + 2
        win[max(rows.min() - 1, 0) : rows.max() + 2, max(cols.min() - reach, 0) : cols.max() + reach + 1] = True
        return win

    def _shadowed_gl(
        self, pc: np.ndarray, valid: np.ndarray, proj: np.ndarray, rot: np.ndarray, baseline: float
    ) -> np.ndarray:
        """Projector shadow by shadow mapping (GL path): render depth from the projector's pose and mark points
        farther from it than what it sees there (tolerance grows with depth for grazing surfaces)."""
        seen = self._gl_depth(proj, rot)
        idx = np.flatnonzero(valid.reshape(-1))
        pc = pc.reshape(-1, 3)[idx].astype(float) - np.array([baseline, 0.0, 0.0])  # projector frame
        zp = -pc[:, 2]
        u = np.rint(self.intr.f * pc[:, 0] / zp + self.intr.cx).astype(int)
        v = np.rint(-self.intr.f * pc[:, 1] / zp + self.intr.cy).astype(int)
        inside = (u >= 0) & (u < self.intr.width) & (v >= 0) & (v < self.intr.height)
        blocked = np.zeros(len(idx), bool)  # outside the projector's image counts as lit: its field is wider
        ui, vi = u[inside], v[inside]
        blocked[inside] = zp[inside] > seen[vi, ui] + 0.004 + 0.01 * zp[inside]
        out = np.zeros(valid.shape, bool)
        out.reshape(-1)[idx[blocked]] = True
        return out

    def _shadowed(
        self, pts: np.ndarray, valid: np.ndarray, proj: np.ndarray, rot: np.ndarray | None = None
    ) -> np.ndarray:
        """Pixels whose point the projector cannot see.  Only rays passing near a non-table geom can be blocked
        (the table is the lowest surface), so only those are cast."""
        m, d = self.model, self.data
        out = np.zeros(valid.shape, bool)
        spheres = self._occluder_spheres()
        if not spheres:
            return out
        idx = np.flatnonzero(valid.reshape(-1))
        p = pts.reshape(-1, 3)[idx]
        seg = p - proj
        length = np.linalg.norm(seg, axis=1)
        u = seg / length[:, None]
        near = np.zeros(len(idx), bool)
        for c, rad in spheres:  # segment-sphere distance test, vectorised over pixels
            t = np.clip(u @ (c - proj), 0, length)
            closest = proj + u * t[:, None]
            behind = length > np.linalg.norm(c - proj) - rad  # points in front of the occluder stay lit
            near |= behind & (np.einsum("ij,ij->i", closest - c, closest - c) < (rad + 1e-3) ** 2)
        sel = idx[near]
        self.last_shadow_rays = len(sel)
        if len(sel) == 0:
            return out
        geom = np.empty(len(sel), np.int32)
        dist = np.empty(len(sel))
        mujoco.mj_multiRay(
            m, d, proj, u[near].reshape(-1).copy(), self.geomgroup, 1, -1, geom, dist, None, len(sel), 100.0
        )
        blocked = (geom >= 0) & (dist < length[near] - 2e-3)
        out.reshape(-1)[sel[blocked]] = True
        return out


def _bounding_sphere(centres: np.ndarray, radii: np.ndarray) -> tuple[np.ndarray, float]:
    c = centres.mean(axis=0)
    return c, float(np.max(np.linalg.norm(centres - c, axis=1) + radii))


def incidence_cos(pc: np.ndarray, rays: np.ndarray) -> np.ndarray:
    """|cos| of the angle between viewing rays (H, W, 3) and the surface normals of the camera-frame point map
    `pc` (central differences, written out per component: the hot loop of the noise model).  0 at borders and
    next to holes (NaN points), which therefore drop out, as edge pixels of a structured-light sensor do."""
    dx = pc[1:-1, 2:] - pc[1:-1, :-2]
    dy = pc[2:, 1:-1] - pc[:-2, 1:-1]
    nx = dx[..., 1] * dy[..., 2] - dx[..., 2] * dy[..., 1]
    ny = dx[..., 2] * dy[..., 0] - dx[..., 0] * dy[..., 2]
    nz = dx[..., 0] * dy[..., 1] - dx[..., 1] * dy[..., 0]
    r = rays[1:-1, 1:-1]
    with np.errstate(invalid="ignore", divide="ignore"):
        c = np.abs(nx * r[..., 0] + ny * r[..., 1] + nz * r[..., 2]) / np.sqrt(nx * nx + ny * ny + nz * nz)
    out = np.zeros(pc.shape[:2], np.float32)
    out[1:-1, 1:-1] = np.nan_to_num(c, nan=0.0)
    return out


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
    return (depth > 0) & np.isin(frame.geom, cam.scene.object_geoms)


def object_cloud(
    cam: DepthCamera,
    frame: Frame,
    depth: np.ndarray,
    rng: np.random.Generator,
    noise: NoiseModel = NoiseModel(),
    k: int = 16,
) -> dict[str, np.ndarray]:
    """Segmented object cloud (world frame) with normals, after the calibration shift of Figure 5.9."""
    pts = cam.points(frame, depth)
    mask = object_mask(cam, frame, depth)
    p = pts[mask]
    shift = calibration_shift(rng, noise.calibration_sigma) if noise.enabled else np.zeros(3)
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
    zu, zv = np.gradient(z)[1], np.gradient(z)[0]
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
    keep = (depth > 0) if mask is None else (mask & (depth > 0))
    d = np.where(keep, depth, 0.0)[top : top + crop, left : left + crop].astype(np.float32)
    k = keep[top : top + crop, left : left + crop].astype(np.float32)
    d_small = cv2.resize(d, (size, size), interpolation=cv2.INTER_AREA)
    k_small = cv2.resize(k, (size, size), interpolation=cv2.INTER_AREA)
    inside = k_small > 0.5
    z = np.where(inside, d_small / np.maximum(k_small, 1e-6), 0.0)
    h_mean, k_gauss = curvatures(z, f * size / crop, smooth_px)
    c0 = 1 - np.clip((z - depth_range[0]) / (depth_range[1] - depth_range[0]), 0, 1)
    c1 = 0.5 + 0.5 * np.tanh(h_mean / mean_scale)
    c2 = 0.5 + 0.5 * np.tanh(k_gauss / gauss_scale)
    img = np.stack([c0, c1, c2], -1)
    img[~inside] = 0
    return np.clip(np.round(img * 255), 0, 255).astype(np.uint8)


def view_poses(row: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """(V, 3) eyes and (V, 3) targets of a scene row's cameras."""
    eye = camera_eye(row["cam_azimuth"], row["cam_elevation"], row["cam_distance"])
    return np.asarray(eye), np.asarray([list(t) for t in row["cam_target"]], float)
