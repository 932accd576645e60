"""The depth sensor's noise model (thesis Section 5.4, Figure 5.9): Kinect-style noise and the projector shadow.

The model imitates the Kinect-style simulator the thesis adapted (Blensor, Section 5.4): a projector offset by a
baseline from the camera casts a second set of rays, and points it cannot see are lost (projector shadow); pixels
seen at grazing angles drop out with a probability rising with the angle; depth gets Gaussian noise growing with
depth squared (axial noise of structured-light sensors); depth is quantised in disparity (1/8 pixel steps over the
baseline).  Then, as in Figure 5.9, one calibration-error vector drawn from N(0, sigma = 0.4 cm) per axis shifts
every point of the cloud (`calibration_shift`; applied by `pipeline.sim.camera.object_cloud`).

Backend independence: the noise model consumes the same random numbers whichever path made the ideal frame
(`pipeline.sim.camera`: GL or ray casting).  Per frame `noise_fields` draws two full-size uniform fields (dropout,
axial) and the calibration shift, whatever the masks, and every step after the ideal depth is shared: incidence
angles by central differences of the ideal point map, shadows by the projector's shadow map of the same scene
(`DepthCamera.projector_depth`: a GL render or rays, by backend).  What differs between the paths is only the ideal
frame: the GL depth buffer's precision (float32 reversed-Z, about 1e-7 relative) and rasterisation versus exact ray
hits on silhouette pixels; these move a few pixels across a dropout or quantisation threshold.

The functions here take the `DepthCamera` whose frame they treat (its intrinsics, pixel rays, model and projector
render); `DepthCamera.noisy` is `noisy_depth` on itself.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

from pipeline.core.masks import mask_bbox

if TYPE_CHECKING:
    from pipeline.sim.camera import DepthCamera, Frame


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


def calibration_shift(rng: np.random.Generator, sigma: float = 0.004) -> np.ndarray:
    """Figure 5.9: one noise vector <dx, dy, dz>, each N(0, sigma), added to every point of a cloud."""
    return rng.normal(0.0, sigma, 3)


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


def noisy_depth(
    cam: DepthCamera,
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
    win = mask_bbox(sel)
    zw, keep = z_ideal[win], sel[win].copy()
    rays = cam.rays_img[win]
    with np.errstate(invalid="ignore", divide="ignore"):
        pc = rays * (zw / -rays[..., 2])[..., None]  # camera-frame points of the ideal depth
    pc[zw <= 0] = np.nan
    normals = surface_normals(pc)  # central differences of the ideal point map, for both backends
    # Projector shadow: a point the projector cannot see gets no pattern, so no depth.  Facing away from the
    # projector (attached shadow) is read off the normal; being hidden behind something (cast shadow) by
    # shadow mapping: the depth the projector sees over the points' window (`projector_depth`: a GL render
    # or rays, by backend), compared with each point's own.
    if noise.shadow:
        cand = keep if region is not None else keep & _shadow_window(cam, frame, valid, noise)[win]
        proj_c = np.array([noise.baseline, 0.0, 0.0], np.float32)  # the projector in the camera frame
        attached = cand & (np.einsum("hwi,hwi->hw", normals, proj_c - pc) < 0)
        keep &= ~attached
        idx = np.flatnonzero(cand & ~attached)
        if len(idx):
            keep.reshape(-1)[idx[_cast_shadow(cam, frame, pc.reshape(-1, 3)[idx], noise.baseline)]] = False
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
    fb = cam.intr.f * noise.baseline
    disp = np.round(fb / np.maximum(z, 1e-9) / noise.disparity_step) * noise.disparity_step
    z = np.where(disp > 0, fb / np.maximum(disp, 1e-9), 0.0)
    z[(z < noise.min_range) | (z > noise.max_range)] = 0.0
    block = out[win]
    block[keep] = z
    return out


def _cast_shadow(cam: DepthCamera, frame: Frame, pc: np.ndarray, baseline: float) -> np.ndarray:
    """(N,) camera-frame points (N, 3) hidden from the projector (at +baseline along the image x axis, same
    orientation: image rows are epipolar lines) behind something nearer: farther than the projector's shadow
    map at their projector pixel by more than 4 mm + 1 % of depth (the map samples pixel centres)."""
    z = -pc[:, 2].astype(np.float64)
    f, cx, cy = cam.intr.f, cam.intr.cx, cam.intr.cy
    u = np.rint(f * (pc[:, 0] - baseline) / z + cx).astype(int)
    v = np.rint(-f * pc[:, 1] / z + cy).astype(int)
    inside = (u >= 0) & (u < cam.intr.width) & (v >= 0) & (v < cam.intr.height)
    out = np.zeros(len(pc), bool)  # outside the projector's image counts as lit: its field is wider
    if not inside.any():
        return out
    ui, vi = u[inside], v[inside]
    rows, cols = slice(int(vi.min()), int(vi.max()) + 1), slice(int(ui.min()), int(ui.max()) + 1)
    seen = cam.projector_depth(frame.eye + frame.rot[:, 0] * baseline, frame.rot, rows, cols)
    zi = z[inside]
    out[inside] = zi > seen[vi - rows.start, ui - cols.start] + 0.004 + 0.01 * zi
    return out


def _occluder_spheres(cam: DepthCamera) -> list[tuple[int, np.ndarray, float]]:
    """(geom, centre, radius): a bounding sphere per geom that can cast a shadow (any visible, colliding geom but
    the table's, the lowest surface)."""
    m, d = cam.model, cam.data
    out = []
    for g in range(m.ngeom):
        if g == cam.scene.table_geom or not cam.geomgroup[min(int(m.geom_group[g]), 5)]:
            continue
        if not (m.geom_contype[g] or m.geom_conaffinity[g]):
            continue
        out.append((g, d.geom_xpos[g].copy(), float(m.geom_rbound[g])))
    return out


def _shadow_window(cam: DepthCamera, frame: Frame, valid: np.ndarray, noise: NoiseModel) -> np.ndarray:
    """Pixels that can lie in a projector shadow: the rows of non-table hits, columns within the largest
    disparity (f b / min range) of them (with a horizontal baseline a shadow lies on its occluder's rows)."""
    occ = valid & (frame.geom != cam.scene.table_geom)
    win = np.zeros(valid.shape, bool)
    if not occ.any():
        return win
    rows, cols = mask_bbox(occ, 0)
    reach = int(np.ceil(cam.intr.f * noise.baseline / max(noise.min_range, 0.05))) + 2
    win[max(rows.start - 1, 0) : rows.stop + 1, max(cols.start - reach, 0) : cols.stop + reach] = True
    return win


def _shadowed_points(cam: DepthCamera, pts: np.ndarray, proj: np.ndarray, own: np.ndarray | None = None) -> np.ndarray:
    """(N,) whether something blocks the projector's ray to each world point (N, 3).  Rays are cast only where
    the segment passes through the bounding sphere of a geom other than the point's own (`own`, its hit geom;
    a convex geom cannot block the way to its own lit side: the caller tests facing separately)."""
    out = np.zeros(len(pts), bool)
    cam.last_shadow_rays = 0
    spheres = _occluder_spheres(cam)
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
    cam.last_shadow_rays = len(sel)
    if len(sel) == 0:
        return out
    geom = np.empty(len(sel), np.int32)
    dist = np.empty(len(sel))
    mujoco.mj_multiRay(
        cam.model, cam.data, proj, u[sel].reshape(-1).copy(), cam.geomgroup, 1, -1, geom, dist, None,
        len(sel), 100.0,
    )  # fmt: skip
    out[sel] = (geom >= 0) & (dist < length[sel] - 2e-3)
    return out


def exact_shadow(cam: DepthCamera, pts: np.ndarray, valid: np.ndarray, proj: np.ndarray, rot: np.ndarray | None = None):
    """(H, W) exact projector shadow of a world point map (H, W, 3) over its `valid` pixels, one ray per point
    near an occluder: the reference the noise model's shadow map is tested against (it is too slow for views of
    many-part meshes: a few microseconds per ray and mesh)."""
    out = np.zeros(valid.shape, bool)
    idx = np.flatnonzero(valid.reshape(-1))
    out.reshape(-1)[idx[_shadowed_points(cam, pts.reshape(-1, 3)[idx], proj)]] = True
    return out
