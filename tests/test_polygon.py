"""warp_ltc.polygon against float64 references written here independently.

The reference splits each polygon into a fan of signed triangles, clips each triangle on its own
and integrates it with the textbook acos formula on normalised vertices, in float64; test 2
checks that reference itself against Gauss-Legendre quadrature of the clamped cosine.
"""

import numpy as np
import warp as wp

from benchmarks.polygon64 import form_factor_ref, random_polygons
from warp_ltc.polygon import (
    CAPACITY, clip_to_horizon, edge_integral, polygon_add, polygon_empty, polygon_form_factor,
)

wp.init()
N_POLYGONS = 100_000
TOL_FF = 1e-5  # error / max(|FF|, FF_FLOOR): relative 1e-5 above the floor, 1e-7 absolute below
# Float32 edge terms are O(1) and cancel down to FF, so below the floor the error is absolute.
FF_FLOOR = 1e-2


def planar_quadrature(poly, order=48):
    """|FF| of a planar convex polygon (n, 3): clip it in its plane at z >= 0 (on positions), then
    Gauss-Legendre over each fan triangle of x_z |n.x| / (pi |x|^4) dA."""
    p = np.asarray(poly, np.float64)
    n = np.cross(p[1] - p[0], p[2] - p[0])
    n /= np.linalg.norm(n)
    out = []
    for a, b in zip(p, np.roll(p, -1, 0)):
        if a[2] >= 0:
            out.append(a)
        if (a[2] > 0 > b[2]) or (a[2] < 0 < b[2]):
            out.append(a + a[2] / (a[2] - b[2]) * (b - a))
    x, w = np.polynomial.legendre.leggauss(order)
    s, t = np.meshgrid(0.5 * (x + 1), 0.5 * (x + 1), indexing="ij")
    ws = np.outer(0.5 * w, 0.5 * w) * s  # Duffy: (s, t) -> a + s (b - a) + s t (c - b)
    total = 0.0
    for i in range(1, len(out) - 1):
        a, b, c = out[0], out[i], out[i + 1]
        q = a + s[..., None] * (b - a) + (s * t)[..., None] * (c - b)
        r2 = np.sum(q * q, -1)
        f = q[..., 2] * np.abs(q @ n) / (np.pi * r2 * r2)
        total += np.linalg.norm(np.cross(b - a, c - b)) * np.sum(ws * f)
    return total


@wp.kernel
def form_factor_kernel(verts: wp.array3d[float], counts: wp.array[int], clip_first: int,
                       out: wp.array[float]):
    i = wp.tid()
    p = polygon_empty()
    for k in range(counts[i]):
        p = polygon_add(p, wp.vec3(verts[i, k, 0], verts[i, k, 1], verts[i, k, 2]))
    if clip_first != 0:  # clip_to_horizon; the clipped polygon then needs no more clipping
        out[i] = polygon_form_factor(clip_to_horizon(p))
    else:
        out[i] = polygon_form_factor(p)


def form_factor_warp(v, clip_first=False):
    counts = wp.array(np.full(len(v), v.shape[1], np.int32), dtype=int)
    out = wp.zeros(len(v), dtype=float)
    wp.launch(form_factor_kernel, len(v), inputs=[wp.array(v, dtype=float), counts, int(clip_first), out])
    return out.numpy().astype(np.float64)


def scaled_error(ff, ref):
    return np.max(np.abs(ff - ref) / np.maximum(np.abs(ref), FF_FLOOR))


def test_01_form_factor_of_1e5_random_polygons():
    rng = np.random.default_rng(1)
    worst, crossing, touching = 0.0, 0, 0
    for kind in ("convex", "star", "cone"):
        for n in (3, 4, 5, 8, 16):
            v = random_polygons(rng, N_POLYGONS // 15 + 1, n, kind)
            z = v[..., 2]
            crossing += np.sum((z.min(1) < 0) & (z.max(1) > 0))
            touching += np.sum(np.any(z == 0, axis=1))
            worst = max(worst, scaled_error(form_factor_warp(v), form_factor_ref(v)))
    print(f"max error / max(|FF|, {FF_FLOOR}): {worst:.2e} ({crossing} crossing, {touching} touching)")
    assert crossing > 20_000 and touching > 10_000
    assert worst <= TOL_FF


def test_02_reference_matches_quadrature():
    rng = np.random.default_rng(2)
    v = random_polygons(rng, 300, 6, "convex", touch=0.0, dtype=np.float64)
    quad = np.array([planar_quadrature(p) for p in v])
    # Keep the integrand smooth: the plane at least 0.3 x the polygon's size from the point.
    n = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    dist = np.abs(np.sum(n * v[:, 0], 1)) / np.linalg.norm(n, axis=1)
    ok = dist > 0.3 * np.linalg.norm(v - v.mean(1, keepdims=True), axis=-1).max(1)
    assert ok.sum() > 150 and np.sum(quad[ok] > 0) > 50
    assert np.max(np.abs(np.abs(form_factor_ref(v)) - quad)[ok]) < 1e-9


def test_03_clip_to_horizon_then_integrate():
    rng = np.random.default_rng(3)
    for kind in ("convex", "star", "cone"):
        v = random_polygons(rng, 5000, 16, kind)
        assert scaled_error(form_factor_warp(v, clip_first=True), form_factor_ref(v)) <= TOL_FF


def test_04_clip_capacity_alternating_16_gon():
    """A planar 16-gon with every other vertex below the horizon clips into CAPACITY vertices."""
    ang = np.arange(16) * 2 * np.pi / 16
    z = np.where(np.arange(16) % 2 == 0, 0.6, -0.3) + 0.2 * np.sin(ang)
    v = np.stack([np.ones(16), 2 * np.cos(ang), z], -1)[None].astype(np.float32)
    assert CAPACITY == 24
    assert abs(form_factor_warp(v, clip_first=True)[0] - form_factor_ref(v)[0]) < 1e-7


def test_05_hemisphere_and_below():
    """A huge quad over the point covers the hemisphere: FF -> 1; one below or on the horizon
    plane (but away from the point) gives 0."""
    big = np.array([[[1e3, 1e3, 1], [1e3, -1e3, 1], [-1e3, -1e3, 1], [-1e3, 1e3, 1]]], np.float32)
    below = big.copy()
    below[..., 2] = -1
    on = np.array([[[2, 1, 0], [2, -1, 0], [1, -1, 0], [1, 1, 0]]], np.float32)
    ff = form_factor_warp(np.concatenate([big, below, on]))
    assert abs(ff[0] - form_factor_ref(big)[0]) < 1e-6 and ff[0] > 0.999
    assert ff[1] == 0.0 and abs(ff[2]) < 1e-7


@wp.kernel
def edge_kernel(v1: wp.array[wp.vec3], v2: wp.array[wp.vec3], out: wp.array[float]):
    i = wp.tid()
    out[i] = edge_integral(v1[i], v2[i])


@wp.kernel
def edge_acos_kernel(v1: wp.array[wp.vec3], v2: wp.array[wp.vec3], out: wp.array[float]):
    """The naive float32 formula, to show that test 06 would catch it."""
    i = wp.tid()
    x = wp.clamp(wp.dot(v1[i], v2[i]), -1.0, 1.0)
    out[i] = wp.acos(x) / wp.sqrt(1.0 - x * x) * wp.cross(v2[i], v1[i])[2]


def edge_pairs(rng, angles):
    """Unit float32 pairs at the given angles, about random axes."""
    v1 = rng.normal(size=(len(angles), 3))
    v1 /= np.linalg.norm(v1, axis=1, keepdims=True)
    w = np.cross(v1, rng.normal(size=v1.shape))
    w /= np.linalg.norm(w, axis=1, keepdims=True)
    v2 = np.cos(angles)[:, None] * v1 + np.sin(angles)[:, None] * w
    return v1.astype(np.float32), v2.astype(np.float32)


def edge_ref(v1, v2):
    """float64 evaluation of the same float32 inputs."""
    a, b = v1.astype(np.float64), v2.astype(np.float64)
    c = np.cross(b, a)
    s = np.linalg.norm(c, axis=1)
    return np.arctan2(s, np.sum(a * b, 1)) / s * c[:, 2]


def edge_warp(kernel, v1, v2):
    out = wp.zeros(len(v1), dtype=float)
    wp.launch(kernel, len(v1), inputs=[wp.array(v1, dtype=wp.vec3), wp.array(v2, dtype=wp.vec3), out])
    return out.numpy().astype(np.float64)


def test_06_edge_integral_near_0_and_pi():
    rng = np.random.default_rng(6)
    small = 10.0 ** rng.uniform(-6, -0.5, 20_000)
    angles = np.concatenate([small, np.pi - small, rng.uniform(0, np.pi, 20_000)])
    v1, v2 = edge_pairs(rng, angles)
    ref = edge_ref(v1, v2)
    scale = np.where(ref != 0, np.abs(ref), 1.0)  # an exactly zero c_z must give exactly 0
    rel = np.abs(edge_warp(edge_kernel, v1, v2) - ref) / scale
    naive = np.abs(edge_warp(edge_acos_kernel, v1, v2) - ref) / scale
    print(f"edge integral max rel error {rel.max():.2e} (naive acos: {np.nanmax(naive):.2e})")
    assert rel.max() <= 1e-6
    assert not np.nanmax(naive) <= 1e-3


def test_07_edge_integral_degenerate():
    v = np.array([[0.3, -0.2, 0.9]], np.float32)
    assert edge_warp(edge_kernel, v, v)[0] == 0.0
    assert edge_warp(edge_kernel, v, 2 * v)[0] == 0.0
