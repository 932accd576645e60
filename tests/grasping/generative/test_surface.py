"""Surface features (thesis Eq. 5.1-5.2): known answers on a sphere, a cylinder and a plane, noise-free and noisy."""

import time

import numpy as np
import pytest

from pipeline.grasping.generative import surface as SF


def view_samples(kind: str, rng: np.random.Generator, spacing=0.0015, noise=0.0):
    """Points of the side of a shape that faces a sensor on the +z axis, on a jittered pixel-like grid."""
    half = 0.05
    g = np.arange(-half, half, spacing)
    x, y = (a.ravel() for a in np.meshgrid(g, g))
    x = x + rng.uniform(-0.3, 0.3, x.shape) * spacing
    y = y + rng.uniform(-0.3, 0.3, y.shape) * spacing
    if kind == "sphere":  # radius 5 cm, centre at the origin
        r = 0.05
        keep = x * x + y * y < (0.9 * r) ** 2
        x, y = x[keep], y[keep]
        z = np.sqrt(r * r - x * x - y * y)
    elif kind == "cylinder":  # radius 4 cm, axis along x
        r = 0.04
        keep = np.abs(y) < 0.9 * r
        x, y = x[keep], y[keep]
        z = np.sqrt(r * r - y * y)
    else:  # plane z = 0
        z = np.zeros_like(x)
    p = np.column_stack([x, y, z])
    return p + rng.normal(0, noise, p.shape) if noise else p


def interior(p, margin=0.02):
    """Points at least `margin` from the sampled patch's border (full neighbourhoods)."""
    return (np.abs(p[:, 0]) < 0.05 - margin) & (np.abs(p[:, 1]) < 0.05 - margin) & (np.hypot(p[:, 0], p[:, 1]) < 0.03)


EYE = np.array([0.0, 0.0, 1.0])


@pytest.mark.parametrize("noise", [0.0, 0.0003])
def test_sphere_curvatures(noise):
    p = view_samples("sphere", np.random.default_rng(0), noise=noise)
    f = SF.surface_features(p, eye=EYE)
    m = interior(p, 0.0)
    m &= np.hypot(p[:, 0], p[:, 1]) < 0.025
    tol = 0.5 if noise == 0 else 2.0
    assert np.median(f.k1[m]) == pytest.approx(20.0, abs=tol)
    assert np.median(f.k2[m]) == pytest.approx(20.0, abs=tol)
    radial = p[m] / np.linalg.norm(p[m], axis=1, keepdims=True)
    assert np.median(np.sum(f.normals[m] * radial, 1)) > 0.999  # outward, towards the sensor


@pytest.mark.parametrize("noise", [0.0, 0.0003])
def test_cylinder_curvatures_and_direction(noise):
    p = view_samples("cylinder", np.random.default_rng(1), noise=noise)
    f = SF.surface_features(p, eye=EYE)
    m = (np.abs(p[:, 0]) < 0.03) & (np.abs(p[:, 1]) < 0.02)
    tol = 0.5 if noise == 0 else 2.0  # a quadric over 15 mm overestimates a 4 cm cylinder by ~3 %
    assert np.median(f.k1[m]) == pytest.approx(25.0, abs=tol + 0.04 * 25)
    assert np.median(f.k2[m]) == pytest.approx(0.0, abs=tol)
    # First principal direction: around the circumference (orthogonal to the x axis), in the tangent plane.
    assert np.median(np.abs(f.dir1[m, 0])) < 0.05
    assert np.abs(np.sum(f.dir1 * f.normals, 1)).max() < 1e-9
    fr = f.frames[m]
    assert np.allclose(np.einsum("nji,njk->nik", fr, fr), np.eye(3), atol=1e-9)
    assert np.allclose(np.linalg.det(fr), 1.0)


@pytest.mark.parametrize("noise", [0.0, 0.0003])
def test_plane_curvatures(noise):
    p = view_samples("plane", np.random.default_rng(2), noise=noise)
    f = SF.surface_features(p, eye=EYE)
    m = interior(p)
    tol = 1e-6 if noise == 0 else 1.5
    assert np.abs(np.median(f.k1[m])) < tol and np.abs(np.median(f.k2[m])) < tol
    assert np.all(f.k1 >= f.k2)
    assert np.all(f.normals[m, 2] > 0.99)


def test_orientation_without_eye_follows_given_normals():
    p = view_samples("plane", np.random.default_rng(3))
    f = SF.surface_features(p, normals=np.tile([0, 0, -1.0], (len(p), 1)))
    assert np.all(f.normals[:, 2] < -0.99)


def test_twenty_thousand_points_in_seconds():
    rng = np.random.default_rng(4)
    p = view_samples("sphere", rng, spacing=0.0007)[:20000]
    t = time.perf_counter()
    f = SF.surface_features(p, eye=EYE)
    assert len(f) == len(p)
    assert time.perf_counter() - t < 5.0  # ~1.4 s on this 2-core machine under load
