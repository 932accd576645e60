"""Rotations and camera frames (pipeline/core/transforms.py): known answers, round trips, and the merged camera frame
bit for bit equal to the two functions it replaced (so no stored pose or silhouette changes)."""

import math

import mujoco
import numpy as np
import pytest

from pipeline.core import transforms as T

RNG_SEED = 20190101


def _unit_quats(rng, n):
    q = rng.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


# ----------------------------------------------------------------------------------------------
# Known answers
# ----------------------------------------------------------------------------------------------
def test_quaternion_known_answers():
    s = math.sqrt(0.5)
    qz90 = np.array([s, 0.0, 0.0, s])  # 90 degrees about z
    assert np.allclose(T.quat_to_mat(qz90), [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-15)
    qx180 = np.array([0.0, 1.0, 0.0, 0.0])
    assert np.allclose(T.quat_to_mat(qx180), np.diag([1.0, -1.0, -1.0]))
    assert np.array_equal(T.quat_to_mat([1.0, 0, 0, 0]), np.eye(3))
    assert np.allclose(T.quat_to_mat([2.0, 0, 0, 0]), np.eye(3))  # normalised first
    # i * j = k (Hamilton)
    i, j, k = np.eye(4)[1], np.eye(4)[2], np.eye(4)[3]
    assert np.array_equal(T.quat_mul(i, j), k) and np.array_equal(T.quat_mul(j, i), -k)
    assert np.array_equal(T.quat_conj([0.5, 0.1, -0.2, 0.3]), [0.5, -0.1, 0.2, -0.3])
    assert np.allclose(T.yaw_quat(math.pi / 2), qz90)
    assert np.allclose(T.mat_to_quat(np.diag([1.0, -1.0, -1.0])), qx180)


def test_axis_angle_and_skew():
    k = np.array([0.2, -0.3, 0.9])
    v = np.array([1.0, 2.0, -0.5])
    assert np.allclose(T.skew(k) @ v, np.cross(k, v))
    assert np.allclose(T.axis_angle_mat([0, 0, 1.0], math.pi / 2), [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-15)
    axis = k / np.linalg.norm(k)
    angles = np.linspace(-3, 3, 7)
    mats = T.axis_angle_mat(axis, angles)
    assert mats.shape == (7, 3, 3)
    quats = np.column_stack([np.cos(angles / 2), np.sin(angles / 2)[:, None] * axis])
    assert np.allclose(mats, T.quat_to_mat(quats), atol=1e-14)


def test_look_at_points_the_camera():
    eye, tgt = np.array([0.3, -0.2, 0.4]), np.array([0.01, 0.02, 0.0])
    r = T.look_at(eye, tgt)
    assert np.allclose(r.T @ r, np.eye(3)) and np.linalg.det(r) == pytest.approx(1.0)
    fwd = (tgt - eye) / np.linalg.norm(tgt - eye)
    assert np.allclose(-r[:, 2], fwd)  # MuJoCo/OpenGL: the camera looks along its -z
    assert r[2, 1] > 0 and abs(r[2, 0]) < 1e-15  # image up points up, image right is horizontal
    down = T.look_at([0.0, 0.0, 1.0], [0.0, 0.0, 0.0])  # straight down: right falls back to +x
    assert np.allclose(down[:, 0], [1, 0, 0]) and np.allclose(down[:, 2], [0, 0, 1])


def test_view_rotation_known_answers():
    r = T.view_rotation(0.0, 0.0)  # from +x, level: rows right (+y), up (+z), forward (-x)
    assert np.allclose(r, [[0, 1, 0], [0, 0, 1], [-1, 0, 0]], atol=1e-12)
    r = T.view_rotation(math.pi / 2, math.radians(30))
    assert np.allclose(r[2], [0, -math.cos(math.radians(30)), -0.5])
    assert np.allclose(r @ r.T, np.eye(3), atol=1e-11)
    top = T.view_rotation(0.3, math.pi / 2)  # straight down: right falls back to +y
    assert np.allclose(top[0], [0, 1, 0])


# ----------------------------------------------------------------------------------------------
# Round trips
# ----------------------------------------------------------------------------------------------
def test_quat_mat_round_trip():
    rng = np.random.default_rng(RNG_SEED)
    q = _unit_quats(rng, 200)
    q = q * np.where(q[:, :1] < 0, -1.0, 1.0)  # mat_to_quat returns w >= 0
    m = T.quat_to_mat(q)
    assert np.allclose(np.einsum("nij,nkj->nik", m, m), np.eye(3), atol=1e-14)
    assert np.allclose(np.linalg.det(m), 1.0)
    assert np.allclose(T.mat_to_quat(m), q, atol=1e-12)
    assert T.mat_to_quat(m.reshape(10, 20, 3, 3)).shape == (10, 20, 4)


def test_quat_mul_composes_rotations_and_conj_inverts():
    rng = np.random.default_rng(RNG_SEED + 1)
    a, b = _unit_quats(rng, 50), _unit_quats(rng, 50)
    assert np.allclose(T.quat_to_mat(T.quat_mul(a, b)), T.quat_to_mat(a) @ T.quat_to_mat(b), atol=1e-14)
    ident = T.quat_mul(a, T.quat_conj(a))
    assert np.allclose(ident, np.tile([1.0, 0, 0, 0], (50, 1)), atol=1e-15)
    # agrees with MuJoCo's own product
    out = np.empty(4)
    mujoco.mju_mulQuat(out, a[0], b[0])
    assert np.allclose(T.quat_mul(a[0], b[0]), out, atol=1e-15)


def test_nlerp_ends_and_short_arc():
    rng = np.random.default_rng(RNG_SEED + 2)
    q0, q1 = _unit_quats(rng, 20), _unit_quats(rng, 20)
    assert np.allclose(T.nlerp(q0, q1, np.zeros((20, 1))), q0)
    ends = T.nlerp(q0, q1, np.ones((20, 1)))
    assert np.allclose(np.abs(np.sum(ends * q1, axis=1)), 1.0)  # q1 or -q1: the same rotation
    mid = T.nlerp(q0, q1, np.full((20, 1), 0.5))
    assert np.allclose(np.linalg.norm(mid, axis=1), 1.0)
    # the short arc: the midpoint is no farther from q0 than from the nearer sign of q1
    assert np.all(np.abs(np.sum(mid * q0, axis=1)) >= np.abs(np.sum(q0 * q1, axis=1)) - 1e-12)


def test_random_quat_is_uniform_and_seeded():
    from scipy import stats

    rng = np.random.default_rng(RNG_SEED + 3)
    q = np.array([T.random_quat(rng) for _ in range(4000)])
    assert np.allclose(np.linalg.norm(q, axis=1), 1.0) and np.all(q[:, 0] >= 0)
    z = T.quat_to_mat(q)[:, :, 2]  # the rotated z axis: uniform on the sphere, so each coordinate ~ U(-1, 1)
    for c in range(3):
        assert stats.kstest(z[:, c], stats.uniform(-1, 2).cdf).pvalue > 1e-3
    a = T.random_quat(np.random.default_rng(5))
    assert np.array_equal(a, T.random_quat(np.random.default_rng(5)))


# ----------------------------------------------------------------------------------------------
# The merged camera frame: bit for bit the two functions it replaced
# ----------------------------------------------------------------------------------------------
def _old_scenes_look_at(eye, target):
    """pipeline/sim/scenes.py `look_at` before the merge, verbatim."""
    fwd = np.asarray(target, float) - np.asarray(eye, float)
    fwd /= np.linalg.norm(fwd)
    right = np.cross(fwd, [0.0, 0.0, 1.0])
    if np.linalg.norm(right) < 1e-9:
        right = np.array([1.0, 0, 0])
    right /= np.linalg.norm(right)
    up = np.cross(right, fwd)
    return np.column_stack([right, up, -fwd])


def _old_objects_view_rotation(azimuth, elevation):
    """pipeline/objects/objectset.py `view_rotation` before the merge, verbatim."""
    ca, sa, ce, se = math.cos(azimuth), math.sin(azimuth), math.cos(elevation), math.sin(elevation)
    eye = np.array([ce * ca, ce * sa, se])
    fwd = -eye
    right = np.cross(fwd, [0.0, 0.0, 1.0])
    right = right / (np.linalg.norm(right) + 1e-12) if np.linalg.norm(right) > 1e-9 else np.array([0.0, 1.0, 0.0])
    up = np.cross(right, fwd)
    return np.stack([right, up, fwd])


def test_look_at_is_bit_identical_to_the_old_scenes_look_at():
    rng = np.random.default_rng(RNG_SEED + 4)
    # the sampler's poses (Section 5.3.3 ranges), arbitrary poses, and the degenerate straight-down view
    az, el = rng.uniform(0, 2 * np.pi, 3000), np.deg2rad(rng.uniform(30, 57, 3000))
    d = rng.uniform(0.45, 0.75, 3000)
    eyes = np.column_stack([d * np.cos(el) * np.cos(az), d * np.cos(el) * np.sin(az), d * np.sin(el)])
    targets = np.column_stack([rng.uniform(-0.05, 0.05, (3000, 2)), np.zeros(3000)])
    eyes = np.vstack([eyes, rng.normal(size=(2000, 3)), [[0.0, 0.0, 1.0], [0.01, 0.0, 0.9]]])
    targets = np.vstack([targets, rng.normal(size=(2000, 3)), [[0.0, 0.0, 0.0], [0.01, 0.0, 0.0]]])
    for eye, target in zip(eyes, targets):
        assert np.array_equal(T.look_at(eye, target), _old_scenes_look_at(eye, target)), (eye, target)


def test_view_rotation_is_bit_identical_to_the_old_view_rotation():
    rng = np.random.default_rng(RNG_SEED + 5)
    views = [(2 * math.pi * k / n, math.radians(e)) for n in (8, 12, 24) for e in (0, 20, 30, 40, 60, 89, 90)
             for k in range(n)]  # fmt: skip
    views += list(zip(rng.uniform(-10, 10, 5000), rng.uniform(-math.pi / 2, math.pi / 2, 5000)))
    for az, el in views:
        assert np.array_equal(T.view_rotation(az, el), _old_objects_view_rotation(az, el)), (az, el)


def test_the_two_conventions_are_one_frame():
    """view_rotation(az, el) = look_at(eye, 0).T with the third row negated (up to view_rotation's 1e-12)."""
    rng = np.random.default_rng(RNG_SEED + 6)
    for az, el in zip(rng.uniform(0, 2 * np.pi, 200), rng.uniform(-1.5, 1.5, 200)):
        eye = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
        opengl = T.look_at(eye, np.zeros(3)).T * np.array([[1.0], [1.0], [-1.0]])
        assert np.allclose(T.view_rotation(az, el), opengl, atol=1e-11)
