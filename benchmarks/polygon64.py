"""Float64 ground truth for spherical polygon integrals, and random polygon generators.

The reference splits each polygon into a fan of signed triangles, clips each triangle on its own
and integrates it with the textbook acos formula on normalised vertices, in float64. It is
independent of warp_ltc.polygon; tests/test_polygon.py checks it against Gauss-Legendre
quadrature, and both the tests and benchmarks.stress compare the Warp kernels with it.
"""

import numpy as np


def edge_integral_acos(u1, u2):
    """acos(u1.u2) * normalize(u2 x u1).z for unit rows, float64."""
    c = np.cross(u2, u1)
    s = np.linalg.norm(c, axis=-1)
    theta = np.arccos(np.clip(np.sum(u1 * u2, -1), -1.0, 1.0))
    return np.where(s > 0, theta * c[..., 2] / np.where(s > 0, s, 1.0), 0.0)


def triangle_form_factor(t):
    """Clipped (z >= 0) form factor of triangles t (B, 3, 3), float64."""
    a, b = t, np.roll(t, -1, axis=1)
    za, zb = a[..., 2], b[..., 2]
    with np.errstate(invalid="ignore", divide="ignore"):
        cross = np.nan_to_num(a + (za / (za - zb))[..., None] * (b - a), posinf=0.0, neginf=0.0)
    cross[..., 2] = 0.0
    # Sutherland-Hodgman slots per edge: its start vertex if kept, then its crossing if any.
    cand = np.stack([a, cross], axis=2).reshape(len(t), 6, 3)
    keep = np.stack([za >= 0, ((za > 0) & (zb < 0)) | ((za < 0) & (zb > 0))], 2).reshape(-1, 6)
    cand = np.take_along_axis(cand, np.argsort(~keep, axis=1, kind="stable")[..., None], axis=1)
    k = keep.sum(1)
    u = cand / np.maximum(np.linalg.norm(cand, axis=-1, keepdims=True), 1e-300)
    j = np.arange(6)[None, :]
    nxt = (j + 1) % np.maximum(k, 1)[:, None]
    e = edge_integral_acos(u, np.take_along_axis(u, nxt[..., None], axis=1))
    return np.where(j < k[:, None], e, 0.0).sum(1) / (2 * np.pi)


def form_factor_ref(polys):
    """Clipped form factor of polygons (B, n, 3) as the sum over the fan (v0, vi, vi+1)."""
    p = np.asarray(polys, np.float64)
    return sum(triangle_form_factor(np.stack([p[:, 0], p[:, i], p[:, i + 1]], 1))
               for i in range(1, p.shape[1] - 1))


def rotate_onto_horizon(v, k):
    """Rotate each polygon (rows of v) about a horizontal axis so that vertex k lands on z = 0."""
    p = v[np.arange(len(v)), k]
    axis = np.cross(p, [0.0, 0.0, 1.0])
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    ang = -np.arcsin(p[:, 2] / np.linalg.norm(p, axis=1))  # Rodrigues, by -elevation
    c, s = np.cos(ang)[:, None, None], np.sin(ang)[:, None, None]
    ax = axis[:, None, :]
    return (v * c + np.cross(ax, v) * s + ax * np.sum(ax * v, -1, keepdims=True) * (1 - c))


def random_polygons(rng, count, n, kind, touch=0.2, dtype=np.float32):
    """(count, n, 3): 'convex' and 'star' are planar, 'cone' is spherical and not."""
    if kind == "cone":  # directions within 80 degrees of a random axis, star-shaped around it
        # Jittered azimuths keep gaps below pi, so the polygon stays in an open hemisphere.
        ang = (np.arange(n) + rng.uniform(0.3, 0.7, (count, n))) * 2 * np.pi / n
        theta = rng.uniform(0.05, np.radians(80), (count, n))
        local = np.stack([np.sin(theta) * np.cos(ang), np.sin(theta) * np.sin(ang), np.cos(theta)], -1)
        q, _ = np.linalg.qr(rng.normal(size=(count, 3, 3)))
        v = np.einsum("bij,bnj->bni", q, local) * rng.uniform(0.5, 2, (count, n, 1))
    else:
        ang = np.sort(rng.uniform(0, 2 * np.pi, (count, n)), axis=1)
        r = np.ones((count, n)) if kind == "convex" else rng.uniform(0.3, 1.0, (count, n))
        axes = rng.normal(size=(count, 2, 3)) * rng.uniform(0.05, 2.0, (count, 2, 1))
        centre = rng.normal(size=(count, 1, 3))
        centre *= rng.uniform(0.3, 4.0, (count, 1, 1)) / np.linalg.norm(centre, axis=-1, keepdims=True)
        v = centre + (r * np.cos(ang))[..., None] * axes[:, None, 0] + (r * np.sin(ang))[..., None] * axes[:, None, 1]
    # A fraction touch the horizon with one vertex (rotated there, then its z set to exactly 0).
    touch = rng.random(count) < touch
    k = rng.integers(0, n, count)
    v[touch] = rotate_onto_horizon(v[touch], k[touch])
    v = v.astype(dtype)
    v[touch, k[touch], 2] = 0.0
    flip = rng.random(count) < 0.5  # both windings
    v[flip] = v[flip, ::-1]
    return v
