"""Rotations and camera frames shared by Part II (thesis Sections 5.3.3 and 5.4): one home for the maths.

Conventions:
- quaternions are (w, x, y, z), MuJoCo's order, and every function is vectorised over leading axes;
- the world frame has z up (the table top of Section 5.3.3 is z = 0);
- a camera frame has x = image right, y = image up; MuJoCo/OpenGL cameras look along their -z axis.

The two camera conventions in use are one computation, `camera_axes` (right = forward x world-up, up = right x
forward):
- `look_at(eye, target)` is the camera-to-world rotation of a MuJoCo camera (columns right, up, -forward), used by
  the depth sensor (pipeline.sim.camera);
- `view_rotation(azimuth, elevation)` is the world-to-camera rotation of an orthographic view of the origin (rows
  right, up, forward), used by the silhouettes of the object set (pipeline.objects.silhouettes).
So `view_rotation(az, el)` equals `look_at(eye, 0).T` with its third row negated, `eye` the unit vector at
(az, el). They keep their own numerics (look_at normalises `target - eye` and `right` exactly, view_rotation
divides `right` by its norm + 1e-12 and falls back to y instead of x looking straight down), so every stored
camera pose and silhouette stays bit for bit what it was; tests/core/test_transforms.py holds both to that.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

WORLD_UP = np.array([0.0, 0.0, 1.0])


# ----------------------------------------------------------------------------------------------
# Quaternions (w, x, y, z)
# ----------------------------------------------------------------------------------------------
def quat_to_mat(q: np.ndarray) -> np.ndarray:
    """Quaternions (..., 4), normalised first, to rotation matrices (..., 3, 3)."""
    q = np.asarray(q, float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


def mat_to_quat(m: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) -> unit quaternions (..., 4) with w >= 0 (MuJoCo's `mju_mat2Quat`)."""
    m = np.asarray(m, float)
    lead = m.shape[:-2]
    flat = m.reshape(-1, 3, 3)
    out = np.empty((flat.shape[0], 4))
    for i, r in enumerate(flat):  # small batches only (poses of a few views/candidates)
        q = np.empty(4)
        mujoco.mju_mat2Quat(q, r.reshape(9).copy())
        out[i] = q if q[0] >= 0 else -q
    return out.reshape(lead + (4,))


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a * b (the rotation b, then a)."""
    aw, ax, ay, az = np.moveaxis(np.asarray(a, float), -1, 0)
    bw, bx, by, bz = np.moveaxis(np.asarray(b, float), -1, 0)
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        -1,
    )


def quat_conj(q: np.ndarray) -> np.ndarray:
    """Conjugate: the inverse rotation of a unit quaternion."""
    return np.asarray(q, float) * np.array([1, -1, -1, -1])


def nlerp(q0: np.ndarray, q1: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Normalised linear quaternion interpolation along the short arc (vectorised; `a` in [0, 1])."""
    sign = np.where(np.sum(q0 * q1, axis=-1, keepdims=True) < 0, -1.0, 1.0)
    q = (1 - a) * q0 + a * sign * q1
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def yaw_quat(yaw: float) -> np.ndarray:
    """A turn by `yaw` radians about the world z axis (gravity)."""
    return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


def random_quat(rng: np.random.Generator) -> np.ndarray:
    """Uniform random rotation (Shoemake's method: three uniforms), w >= 0."""
    u1, u2, u3 = rng.random(3)
    q = np.array(
        [
            math.sqrt(1 - u1) * math.sin(2 * math.pi * u2),
            math.sqrt(1 - u1) * math.cos(2 * math.pi * u2),
            math.sqrt(u1) * math.sin(2 * math.pi * u3),
            math.sqrt(u1) * math.cos(2 * math.pi * u3),
        ]
    )
    return q if q[0] >= 0 else -q


# ----------------------------------------------------------------------------------------------
# Axis-angle
# ----------------------------------------------------------------------------------------------
def skew(k: np.ndarray) -> np.ndarray:
    """The cross-product matrix K of a 3-vector: K @ v == np.cross(k, v)."""
    return np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])


def axis_angle_mat(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rotation matrices about unit `axis` (3,) by angles (...,) (Rodrigues: I + sin K + (1 - cos) K^2)."""
    kx = skew(np.asarray(axis, float))
    s = np.sin(angle)[..., None, None]
    c = np.cos(angle)[..., None, None]
    return np.eye(3) + s * kx + (1 - c) * (kx @ kx)


# ----------------------------------------------------------------------------------------------
# Camera frames (z up)
# ----------------------------------------------------------------------------------------------
def camera_axes(forward: np.ndarray, *, eps: float = 0.0, fallback_right=(1.0, 0.0, 0.0)) -> np.ndarray:
    """Rows (right, up, forward) of a camera looking along the unit vector `forward`, image up towards world z.

    right = forward x z / (|forward x z| + eps) and up = right x forward; looking straight up or down
    (|forward x z| < 1e-9) right is `fallback_right`.
    """
    right = np.cross(forward, WORLD_UP)
    norm = np.linalg.norm(right)
    right = np.array(fallback_right, float) if norm < 1e-9 else right / (norm + eps)
    up = np.cross(right, forward)
    return np.stack([right, up, forward])


def look_at(eye: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Camera-to-world rotation, MuJoCo/OpenGL convention: columns right, up, -forward (the camera looks along
    -z, y is image up)."""
    fwd = np.asarray(target, float) - np.asarray(eye, float)
    fwd /= np.linalg.norm(fwd)
    right, up, _ = camera_axes(fwd)
    return np.column_stack([right, up, -fwd])


def view_rotation(azimuth: float, elevation: float) -> np.ndarray:
    """World-to-camera rotation of an orthographic camera looking at the origin from (azimuth, elevation):
    rows are the image right, image up and viewing direction (towards the object)."""
    ca, sa, ce, se = math.cos(azimuth), math.sin(azimuth), math.cos(elevation), math.sin(elevation)
    eye = np.array([ce * ca, ce * sa, se])
    return camera_axes(-eye, eps=1e-12, fallback_right=(0.0, 1.0, 0.0))


# Vectorised over leading axes, for the generative model's batched hot path (mat_to_quat above goes through MuJoCo
# one matrix at a time and stays for the results that were computed with it).
def rot_to_quat(r: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) -> unit quaternions (..., 4), w >= 0 (vectorised Shepperd)."""
    r = np.asarray(r, float)
    lead = r.shape[:-2]
    m = r.reshape(-1, 3, 3)
    tr = m[:, 0, 0] + m[:, 1, 1] + m[:, 2, 2]
    diag = np.stack([tr, m[:, 0, 0], m[:, 1, 1], m[:, 2, 2]], axis=1)
    k = np.argmax(diag, axis=1)
    q = np.empty((len(m), 4))
    s = np.sqrt(np.maximum(1 + 2 * diag[np.arange(len(m)), k] - tr, 1e-12)) * 2  # 4 * |component k|
    for case in range(4):
        sel = k == case
        if not sel.any():
            continue
        a, ss = m[sel], s[sel]
        if case == 0:
            q[sel] = np.stack(
                [
                    ss / 4,
                    (a[:, 2, 1] - a[:, 1, 2]) / ss,
                    (a[:, 0, 2] - a[:, 2, 0]) / ss,
                    (a[:, 1, 0] - a[:, 0, 1]) / ss,
                ],
                1,
            )
        elif case == 1:
            q[sel] = np.stack(
                [
                    (a[:, 2, 1] - a[:, 1, 2]) / ss,
                    ss / 4,
                    (a[:, 0, 1] + a[:, 1, 0]) / ss,
                    (a[:, 0, 2] + a[:, 2, 0]) / ss,
                ],
                1,
            )
        elif case == 2:
            q[sel] = np.stack(
                [
                    (a[:, 0, 2] - a[:, 2, 0]) / ss,
                    (a[:, 0, 1] + a[:, 1, 0]) / ss,
                    ss / 4,
                    (a[:, 1, 2] + a[:, 2, 1]) / ss,
                ],
                1,
            )
        else:
            q[sel] = np.stack(
                [
                    (a[:, 1, 0] - a[:, 0, 1]) / ss,
                    (a[:, 0, 2] + a[:, 2, 0]) / ss,
                    (a[:, 1, 2] + a[:, 2, 1]) / ss,
                    ss / 4,
                ],
                1,
            )
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    q[q[:, 0] < 0] *= -1
    return q.reshape(lead + (4,))


def rotvec_to_quat(v: np.ndarray) -> np.ndarray:
    """Rotation vectors (..., 3) -> quaternions (..., 4)."""
    v = np.asarray(v, float)
    a = np.linalg.norm(v, axis=-1, keepdims=True)
    s = np.where(a > 1e-12, np.sin(a / 2) / np.maximum(a, 1e-12), 0.5)
    return np.concatenate([np.cos(a / 2), v * s], axis=-1)


def quat_rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vectors (..., 3) by quaternions (..., 4)."""
    q = np.asarray(q, float)
    w, u = q[..., :1], q[..., 1:]
    t = 2 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def normalise(q: np.ndarray) -> np.ndarray:
    return q / np.linalg.norm(q, axis=-1, keepdims=True)
