"""Float64 ground truths for the path-tracer tests, independent of the Warp kernels."""

from __future__ import annotations

import numpy as np


# A quad 1e-2 above the shading point and 1e5 times wider: it covers the upper hemisphere but
# for 1e-5 of its solid angle at the horizon (local frame, z up), so an LTC's integral over it
# is the LTC's mass above the horizon.
HEMISPHERE_QUAD = np.array([[-1e3, -1e3, 1e-2], [1e3, -1e3, 1e-2], [1e3, 1e3, 1e-2], [-1e3, 1e3, 1e-2]])


def polygon_irradiance(p: np.ndarray, n: np.ndarray, verts: np.ndarray) -> np.ndarray:
    """Lambert's formula: E / L = (1 / 2pi) sum_i angle_i (n . unit(v_i x v_i+1)).

    p (K, 3) points, n (3,) normal, verts (V, 3) polygon corners wound so that the result is
    positive when the polygon faces the points. Returns the form factor times pi, i.e. E / L.
    The polygon must lie wholly above every point's horizon.
    """
    v = verts[None, :, :] - p[:, None, :]
    v /= np.linalg.norm(v, axis=-1, keepdims=True)
    w = np.roll(v, -1, axis=1)
    c = np.cross(v, w)
    ang = np.arctan2(np.linalg.norm(c, axis=-1), np.sum(v * w, -1))
    g = c / np.maximum(np.linalg.norm(c, axis=-1, keepdims=True), 1e-300)
    return np.abs(0.5 * np.sum(ang * (g @ n), axis=1))


def disk_polygon(center, ax, ay, radius, sides=1024) -> np.ndarray:
    """A regular polygon inscribed in the disk; its irradiance error is ~(pi / sides)^2 / 6."""
    a = np.linspace(0, 2 * np.pi, sides, endpoint=False)
    return center + radius * (np.cos(a)[:, None] * ax + np.sin(a)[:, None] * ay)


def sphere_irradiance(p: np.ndarray, n: np.ndarray, center, radius) -> np.ndarray:
    """E / L of a uniform sphere wholly above the horizon: pi sin^2(alpha) cos(theta)."""
    d = center - p
    dist = np.linalg.norm(d, axis=1)
    return np.pi * (radius / dist) ** 2 * (d @ n) / dist


def pixel_floor_points(cam, width: int, height: int, sub: int = 6) -> np.ndarray:
    """(H, W, sub*sub, 3) points where a stratified grid of rays per pixel meets plane y = 0."""
    o = np.array(cam.origin, np.float64)
    f, r, u = (np.array(v, np.float64) for v in (cam.forward, cam.right, cam.up))
    s = (np.arange(sub) + 0.5) / sub
    xs = (np.arange(width)[:, None] + s[None, :]).reshape(-1)
    ys = (np.arange(height)[:, None] + s[None, :]).reshape(-1)
    sx = 2.0 * xs / width - 1.0
    sy = 1.0 - 2.0 * ys / height
    d = f[None, None] + sy[:, None, None] * u[None, None] + sx[None, :, None] * r[None, None]
    t = -o[1] / d[..., 1]
    pts = o + t[..., None] * d  # (H*sub, W*sub, 3)
    pts = pts.reshape(height, sub, width, sub, 3).transpose(0, 2, 1, 3, 4)
    return pts.reshape(height, width, sub * sub, 3)
