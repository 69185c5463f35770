"""warp_ltc.silhouette: the silhouette loop of a convex mesh light integrates like its front
triangles one by one, for a cube and a UV-sphere mesh, with the identity and random LTCs."""

import time

import numpy as np
import pytest
import warp as wp

from warp_ltc.polygon import ltc_evaluate
from warp_ltc.silhouette import (
    MeshEdges, build_mesh_edges, silhouette_loop, silhouette_ltc_evaluate, triangles_ltc_evaluate,
)

wp.init()
TOL = 1e-5  # |loop - triangles| / max(|triangles|, 1e-2), as for polygons (test_polygon.py)


def cube():
    p = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], np.float32) - 0.5
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    tris = [t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))]
    return p, np.array(tris, np.int32)


def uv_sphere(seg=24, rings=12):
    """Counter-clockwise seen from outside, with fans at the poles."""
    th = np.pi * np.arange(1, rings) / rings
    ph = 2 * np.pi * np.arange(seg) / seg
    ring = np.stack([np.sin(th)[:, None] * np.cos(ph), np.sin(th)[:, None] * np.sin(ph),
                     np.cos(th)[:, None] + 0 * ph], -1).reshape(-1, 3)
    p = np.concatenate([[[0, 0, 1]], ring, [[0, 0, -1]]]).astype(np.float32)
    idx = lambda r, s: 1 + r * seg + s % seg
    tris = [(0, idx(0, s), idx(0, s + 1)) for s in range(seg)]
    for r in range(rings - 2):
        for s in range(seg):
            a, b, c, d = idx(r, s), idx(r + 1, s), idx(r + 1, s + 1), idx(r, s + 1)
            tris += [(a, b, c), (a, c, d)]
    tris += [(len(p) - 1, idx(rings - 2, s + 1), idx(rings - 2, s)) for s in range(seg)]
    return p, np.array(tris, np.int32)


@wp.kernel
def mesh_kernel(m: MeshEdges, x: wp.array[wp.vec3], minv: wp.array[wp.mat33], mode: int,
                out: wp.array[float]):
    i = wp.tid()
    if mode == 0:
        out[i] = triangles_ltc_evaluate(minv[i], m, x[i])
    elif mode == 1:
        out[i] = silhouette_ltc_evaluate(minv[i], m, x[i])
    else:
        out[i] = ltc_evaluate(minv[i], silhouette_loop(m, x[i]))


def run(m, x, minv, mode):
    out = wp.zeros(len(x), dtype=float)
    wp.launch(mesh_kernel, len(x), inputs=[m, wp.array(x, dtype=wp.vec3), wp.array(minv, dtype=wp.mat33), mode, out])
    return out.numpy().astype(np.float64)


def setup(rng, count, radius):
    """Shading points around the mesh (some with it across their horizon), identity or random
    positive-determinant LTC inverses (upper triangular, like fitted ones after the tangent)."""
    x = rng.normal(size=(count, 3))
    x *= rng.uniform(radius, 4 * radius, (count, 1)) / np.linalg.norm(x, axis=1, keepdims=True)
    minv = np.tile(np.eye(3, dtype=np.float32), (count, 1, 1))
    k = rng.random(count) < 0.5
    u = np.triu(rng.normal(scale=0.7, size=(k.sum(), 3, 3)))
    d = np.arange(3)
    u[:, d, d] = np.abs(u[:, d, d]) + 0.1  # positive diagonal: det > 0, the winding is kept
    minv[k] = u
    return x.astype(np.float32), minv


@pytest.mark.parametrize("shape", ["cube", "sphere"])
def test_01_loop_matches_triangles(shape):
    p, t = cube() if shape == "cube" else uv_sphere()
    m = build_mesh_edges(p, t)
    x, minv = setup(np.random.default_rng(21), 20_000, 1.0)
    tri, loop = run(m, x, minv, 0), run(m, x, minv, 1)
    crossing = np.sum((x[:, 2] > -1) & (x[:, 2] < 1))
    err = np.abs(loop - tri) / np.maximum(np.abs(tri), 1e-2)
    print(f"{shape}: max error {err.max():.2e}, {crossing} points with the light across the horizon")
    assert crossing > 5000 and tri.min() > -1e-6 and np.sum(tri > 1e-2) > 5000
    assert err.max() <= TOL


def test_02_cube_loop_as_polygon():
    m = build_mesh_edges(*cube())
    x, minv = setup(np.random.default_rng(22), 5000, 1.0)
    tri, poly = run(m, x, minv, 0), run(m, x, minv, 2)
    assert np.max(np.abs(poly - tri) / np.maximum(np.abs(tri), 1e-2)) <= TOL


def test_03_adjacency_and_loop_length():
    p, t = uv_sphere()
    m = build_mesh_edges(p, t)
    faces = m.edge_faces.numpy()
    assert len(faces) == 3 * len(t) // 2 and np.all(faces >= 0)  # closed: E = 3T / 2
    with pytest.raises(ValueError):
        build_mesh_edges(p, np.concatenate([t[:1, ::-1], t[1:]]))


def test_04_cost_loop_vs_triangles():
    """Not a pass/fail figure: the CPU cost ratio, printed for benchmarks/."""
    m = build_mesh_edges(*uv_sphere())
    x, minv = setup(np.random.default_rng(24), 20_000, 1.0)
    times = []
    for mode in (0, 1):
        run(m, x[:10], minv[:10], mode)
        t0 = time.perf_counter()
        run(m, x, minv, mode)
        times.append(time.perf_counter() - t0)
    print(f"sphere mesh (528 triangles), CPU: triangles {times[0]:.3f} s, loop {times[1]:.3f} s")
