"""Occluder and light configurations for tests/test_visibility.py and benchmarks.stress, the kernel that evaluates them, and an independent float64 Monte Carlo
reference (numpy: area sampling of the rectangle, Moller-Trumbore against every triangle)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import warp as wp

from warp_ltc.light_shapes import rect_polygon
from warp_ltc.occluders import OccluderData, Occluders
from warp_ltc.gnomonic import gnomonic_frame
from warp_ltc.visibility import ShadowedIntegral, light_hull, visible_integrals
from warp_ltc.visible_light import shadowed_light_integral


def cube():
    p = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], np.float64)
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    return p, np.array([t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))], np.int32)


def icosahedron():
    g = (1 + 5 ** 0.5) / 2
    p = np.array([[-1, g, 0], [1, g, 0], [-1, -g, 0], [1, -g, 0], [0, -1, g], [0, 1, g], [0, -1, -g], [0, 1, -g],
                  [g, 0, -1], [g, 0, 1], [-g, 0, -1], [-g, 0, 1]], np.float64) / np.sqrt(1 + g * g)
    t = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4), (11, 10, 2), (10, 7, 6),
         (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8), (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10),
         (8, 6, 7), (9, 8, 1)]
    return p, np.array(t, np.int32)


def uv_sphere(center, radius, n_lon=64, n_lat=32):
    """A convex UV sphere whose silhouette has about n_lon vertices (far longer than a polygon)."""
    th = np.pi * np.arange(1, n_lat) / n_lat
    ph = 2 * np.pi * np.arange(n_lon) / n_lon
    ring = np.stack([np.outer(np.sin(th), np.cos(ph)), np.outer(np.sin(th), np.sin(ph)),
                     np.outer(np.cos(th), np.ones(n_lon))], -1).reshape(-1, 3)
    p = np.concatenate([[[0, 0, 1]], ring, [[0, 0, -1]]])
    v = lambda j, i: 1 + j * n_lon + i % n_lon  # noqa: E731
    t = [(0, v(0, i), v(0, i + 1)) for i in range(n_lon)]
    t += [(len(p) - 1, v(n_lat - 2, i + 1), v(n_lat - 2, i)) for i in range(n_lon)]
    for j in range(n_lat - 2):
        for i in range(n_lon):
            t += [(v(j, i), v(j + 1, i), v(j + 1, i + 1)), (v(j, i), v(j + 1, i + 1), v(j, i + 1))]
    t = np.array(t, np.int32)
    n = np.cross(p[t[:, 1]] - p[t[:, 0]], p[t[:, 2]] - p[t[:, 0]])
    assert np.all(np.sum(n * p[t].mean(1), 1) > 0), "outward winding"
    return p * radius + np.asarray(center, np.float64), t


def box(center, half, rot=None):
    p, t = cube()
    p = p * np.asarray(half, np.float64)
    if rot is not None:
        p = p @ np.asarray(rot).T
    return p + np.asarray(center, np.float64), t


def affine(shape, A, center):
    """A convex shape under x -> A x + center; det(A) > 0 keeps the winding outward."""
    p, t = shape
    return p @ A.T + center, t


@dataclass
class Config:
    x: np.ndarray  # shading point
    n: np.ndarray  # its normal
    c: np.ndarray  # rectangle centre; half-extent vectors ex, ey; emits towards -(ex x ey)
    ex: np.ndarray
    ey: np.ndarray
    parts: list = field(default_factory=list)  # (points, triangles) convex occluders

    def shifted(self, o):
        return Config(self.x + o, self.n, self.c + o, self.ex, self.ey, [(p + o, t) for p, t in self.parts])


def random_rotation(rng):
    q = rng.normal(size=4)
    a, b, c, d = q / np.linalg.norm(q)
    return np.array([[a*a+b*b-c*c-d*d, 2*(b*c-a*d), 2*(b*d+a*c)], [2*(b*c+a*d), a*a-b*b+c*c-d*d, 2*(c*d-a*b)],
                     [2*(b*d-a*c), 2*(c*d+a*b), a*a-b*b-c*c+d*d]])


def unit(v):
    return v / np.linalg.norm(v)


def random_config(rng, k_max=4):
    """A rectangle 1-3 units away (sometimes across the horizon) and 1..k_max affine boxes or
    icosahedra, most between the point and the light, some partly outside its cone, some behind
    the point."""
    n = unit(rng.normal(size=3))
    while True:
        dcen = unit(rng.normal(size=3))
        if dcen @ n > -0.25:
            break
    c = dcen * rng.uniform(1.0, 3.0)
    facing = unit(-dcen + 0.6 * rng.normal(size=3))  # emitting normal, roughly towards x
    ex = unit(np.cross(facing, rng.normal(size=3)))
    ey = np.cross(ex, facing)  # ex x ey = -facing: emits towards facing
    ex, ey = ex * rng.uniform(0.1, 1.0), ey * rng.uniform(0.1, 1.0)
    if c @ np.cross(ex, ey) <= 0:
        ey = -ey
    parts = []
    dist = np.linalg.norm(c)
    for _ in range(rng.integers(1, k_max + 1)):
        y = c + rng.uniform(-1.3, 1.3) * ex + rng.uniform(-1.3, 1.3) * ey
        s = rng.uniform(-0.3, 0.85) if rng.random() < 0.1 else rng.uniform(0.15, 0.85)
        ctr = s * y
        room = max(min(abs(s), 1 - s) * dist * 0.45, 0.02)
        A = random_rotation(rng) @ np.diag(rng.uniform(0.1, 1.0, 3)) * room
        parts.append(affine(cube() if rng.random() < 0.5 else icosahedron(), A, ctr))
    return Config(np.zeros(3), n, c, ex, ey, parts)


@wp.kernel(enable_backward=False)
def visibility_kernel(occ: OccluderData, x: wp.array[wp.vec3], nrm: wp.array[wp.vec3], c: wp.array[wp.vec3],
                      ex: wp.array[wp.vec3], ey: wp.array[wp.vec3], minv: wp.array[wp.mat33],
                      e: wp.array[wp.vec2], unshadowed: wp.array[wp.vec2], stats: wp.array[wp.vec4i],
                      flags: wp.array[int], union_only: int):
    """union_only: skip visible_light's one-occluder path (visibility.visible_integrals for every
    pair that survives step 1), to check that path against the general one."""
    i = wp.tid()
    nz = nrm[i]
    t = wp.normalize(wp.cross(wp.where(wp.abs(nz[0]) < 0.9, wp.vec3(1.0, 0.0, 0.0), wp.vec3(0.0, 1.0, 0.0)), nz))
    R = wp.matrix_from_rows(t, wp.cross(nz, t), nz)
    light = rect_polygon(c[i] - x[i], ex[i], ey[i], 0)
    r = shadowed_light_integral(occ, x[i], R, minv[i] * R, light, True)
    if union_only != 0 and r.tested > r.culled:
        u = ShadowedIntegral()
        u.unshadowed = r.unshadowed
        u.e = r.unshadowed
        f = gnomonic_frame(light)
        r = visible_integrals(occ, x[i], R, minv[i] * R, light, True, f, light_hull(x[i], light, f), u)
    e[i] = r.e
    unshadowed[i] = r.unshadowed
    stats[i] = wp.vec4i(r.tested, r.culled, r.overlapping, r.pieces)
    flags[i] = r.flags


def grid_offsets(n, spacing=8.0):
    """Configurations side by side in a cube grid, so that one BVH serves them all and each
    point's query meets only its own occluders (lights reach 4 units at most)."""
    k = int(np.ceil(n ** (1 / 3)))
    i = np.arange(n)
    return np.stack([i % k, (i // k) % k, i // (k * k)], 1) * spacing


def spread(configs):
    """The configurations moved to their grid cells. Evaluate and Monte Carlo the moved ones:
    both then see the same float32 geometry (far from the origin it rounds differently)."""
    return [cf.shifted(o) for cf, o in zip(configs, grid_offsets(len(configs)))]


def evaluate(configs, minv=None, device="cpu", union_only=False):
    """Analytic results for configurations (in one BVH: spread them first if there are
    several): dict of numpy arrays. union_only: see visibility_kernel."""
    n = len(configs)
    cs = configs
    occ = Occluders([pt for cf in cs for pt in cf.parts], device=device)
    arr = lambda v, dt: wp.array(np.asarray(v, np.float32), dtype=dt, device=device)
    minv = np.tile(np.eye(3), (n, 1, 1)) if minv is None else minv
    out = {k: wp.zeros(n, dtype=dt, device=device) for k, dt in
           (("e", wp.vec2), ("unshadowed", wp.vec2), ("stats", wp.vec4i), ("flags", int))}
    wp.launch(visibility_kernel, n, device=device, inputs=[
        occ.data, arr([cf.x for cf in cs], wp.vec3), arr([cf.n for cf in cs], wp.vec3), arr([cf.c for cf in cs], wp.vec3),
        arr([cf.ex for cf in cs], wp.vec3), arr([cf.ey for cf in cs], wp.vec3), arr(minv, wp.mat33),
        out["e"], out["unshadowed"], out["stats"], out["flags"], int(union_only)])
    return {k: v.numpy() for k, v in out.items()}


# --- float64 Monte Carlo reference -------------------------------------------------------------


def segment_blocked(x, y, tris):
    """x (B, 3), y (B, M, 3) segment ends, tris (B, T, 3, 3): (B, M) True where a segment x->y
    crosses a triangle at 0 < t < 1 (Moller-Trumbore; padded triangles are degenerate)."""
    v0, v1, v2 = tris[:, :, 0], tris[:, :, 1], tris[:, :, 2]
    e1, e2 = v1 - v0, v2 - v0
    d = y - x[:, None]
    pvec = np.cross(d[:, :, None], e2[:, None])  # B M T 3
    det = np.einsum("btk,bmtk->bmt", e1, pvec)
    ok = np.abs(det) > 1e-300
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    tvec = x[:, None] - v0  # B T 3
    u = np.einsum("btk,bmtk->bmt", tvec, pvec) * inv
    qvec = np.cross(tvec, e1)  # B T 3
    v = np.einsum("bmk,btk->bmt", d, qvec) * inv
    t = np.einsum("btk,btk->bt", e2, qvec)[:, None] * inv
    hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0) & (t < 1)
    return hit.any(-1)


def mc_occluded(configs, m, rng, batch=256):
    """Per configuration: the occluded part of the form factor (mean of A cos cos' / (pi r^2)
    over uniform light points that some triangle hides), that mean's sample variance, and the
    mean of the squared weight over all points (hidden or not), from which the variance that a
    predicted occluded fraction implies follows (see predicted_variance)."""
    mean, var, w2 = np.zeros(len(configs)), np.zeros(len(configs)), np.zeros(len(configs))
    support = np.zeros(len(configs), int)
    for b0 in range(0, len(configs), batch):
        cb = configs[b0:b0 + batch]
        B = len(cb)
        tmax = max(sum(len(t) for _, t in cf.parts) for cf in cb)
        tris = np.zeros((B, max(tmax, 1), 3, 3))
        for i, cf in enumerate(cb):
            tt = np.concatenate([p.astype(np.float32).astype(np.float64)[t] for p, t in cf.parts]) if cf.parts else np.zeros((0, 3, 3))
            tris[i, :len(tt)] = tt
        f32 = lambda k: np.array([getattr(cf, k) for cf in cb], np.float32).astype(np.float64)
        x, n, c, ex, ey = f32("x"), f32("n"), f32("c"), f32("ex"), f32("ey")
        s = rng.uniform(-1, 1, (B, m, 2))
        y = c[:, None] + s[..., :1] * ex[:, None] + s[..., 1:] * ey[:, None]
        ln = np.cross(ex, ey)
        area = 4 * np.linalg.norm(ln, axis=1)
        ln = -ln / np.linalg.norm(ln, axis=1, keepdims=True)  # emitting side
        d = y - x[:, None]
        r2 = np.sum(d * d, -1)
        cos_x = np.maximum(np.einsum("bmk,bk->bm", d, n), 0) / np.sqrt(r2)
        cos_l = np.maximum(-np.einsum("bmk,bk->bm", d, ln), 0) / np.sqrt(r2)
        w = area[:, None] * cos_x * cos_l / (np.pi * r2)
        wb = w * segment_blocked(x, y, tris)
        mean[b0:b0 + B] = wb.mean(1)
        var[b0:b0 + B] = wb.var(1, ddof=1) / m
        w2[b0:b0 + B] = np.mean(w * w, 1)
        support[b0:b0 + B] = np.sum(w > 0, 1)
    mc_occluded.support = support  # samples with nonzero weight, per configuration
    return mean, var, w2


def predicted_variance(occluded, unshadowed, w2, m):
    """Variance of the m-sample occluded estimate if the analytic occluded part is right and
    hiding is independent of the weight. The sample variance is 0 whenever no sample hits a
    small occluder, so tests use the larger of the two."""
    frac = np.clip(occluded / np.maximum(unshadowed, 1e-30), 0, 1)
    return np.maximum(w2 * frac - occluded ** 2, 0) / m
