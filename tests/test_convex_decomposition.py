"""warp_ltc.convex_decomposition: convex meshes stay whole; non-convex ones split into few convex
parts covering each triangle once; and, end to end, the parts' silhouette loops sum to the whole
mesh's front triangles integrated one by one, with the identity and random LTCs."""

import functools
import time

import numpy as np
import pytest
import warp as wp

from convex_meshes import l_shape, open_frustum, ring_of_boxes, star_prism, torus
from test_silhouette import cube, uv_sphere
from warp_ltc.convex_decomposition import convex_parts, default_tol, is_convex
from warp_ltc.convex_part_checks import MeshTopology, loop_safe
from warp_ltc.silhouette import (
    MeshEdges, build_mesh_edges, silhouette_ltc_evaluate, triangles_ltc_evaluate,
)

wp.init()
TOL = 1e-5  # |parts - triangles| / max(|triangles|, 1e-2), as in test_silhouette.py
SOLIDS = {"L": l_shape, "ring": ring_of_boxes, "star": star_prism, "torus": torus}
MAX_PARTS = {"L": 3, "ring": 7, "star": 6, "torus": 144}  # torus: at most T / 4 (576 triangles)


@functools.cache
def parts_of(name: str):
    """Decomposed once per session: the torus takes seconds on one CPU thread."""
    return convex_parts(*SOLIDS[name]()[:2])


@wp.kernel
def evaluate(m: MeshEdges, x: wp.array[wp.vec3], minv: wp.array[wp.mat33], loop: int,
             out: wp.array[float]):
    i = wp.tid()
    if loop != 0:
        out[i] = silhouette_ltc_evaluate(minv[i], m, x[i])
    else:
        out[i] = triangles_ltc_evaluate(minv[i], m, x[i])


def run(m: MeshEdges, x: np.ndarray, minv: np.ndarray, loop: bool) -> np.ndarray:
    out = wp.zeros(len(x), dtype=float)
    x, minv = wp.array(x, dtype=wp.vec3), wp.array(minv, dtype=wp.mat33)
    wp.launch(evaluate, len(x), inputs=[m, x, minv, int(loop), out])
    return out.numpy().astype(np.float64)


def outside_points(rng, points, inside, count):
    """Shading points in twice the bounding box, outside the solid (so also in its dents and
    holes), with the identity LTC for half and random upper-triangular ones (det > 0) for half."""
    lo, hi = points.min(0), points.max(0)
    x = rng.uniform(lo - (hi - lo) / 2, hi + (hi - lo) / 2, (3 * count, 3))
    x = x[~inside(x)][:count].astype(np.float32)
    minv = np.tile(np.eye(3, dtype=np.float32), (len(x), 1, 1))
    k = rng.random(len(x)) < 0.5
    u = np.triu(rng.normal(scale=0.7, size=(k.sum(), 3, 3)))
    u[:, range(3), range(3)] = np.abs(u[:, range(3), range(3)]) + 0.1
    minv[k] = u
    return x, minv


@pytest.mark.parametrize("shape", ["cube", "sphere"])
def test_01_convex_mesh_is_one_part(shape):
    p, t = cube() if shape == "cube" else uv_sphere()
    parts = convex_parts(p, t)
    assert is_convex(p, t) and len(parts) == 1 and parts[0].closed
    assert np.array_equal(parts[0].faces, np.arange(len(t)))


@pytest.mark.parametrize("name", SOLIDS)
def test_02_parts_are_convex_and_cover_once(name):
    p, t, _ = SOLIDS[name]()
    parts = parts_of(name)
    topo, tol = MeshTopology(p, t), default_tol(p)
    assert not is_convex(p, t)
    assert np.array_equal(np.sort(np.concatenate([q.faces for q in parts])), np.arange(len(t)))
    for q in parts:
        assert is_convex(q.points, q.triangles, tol) and loop_safe(topo, q.faces, tol)
        assert np.array_equal(q.points[q.triangles], p[t[q.faces]])  # same triangles, same winding


@pytest.mark.parametrize("name", SOLIDS)
def test_03_few_parts(name):
    p, t, _ = SOLIDS[name]()
    n = len(parts_of(name))
    print(f"{name}: {len(t)} triangles -> {n} parts")
    assert 1 < n <= MAX_PARTS[name]


@pytest.mark.parametrize("name", SOLIDS)
def test_04_parts_sum_to_front_triangles(name):
    p, t, inside = SOLIDS[name]()
    x, minv = outside_points(np.random.default_rng(41), p, inside, 4000)
    whole = run(build_mesh_edges(p, t), x, minv, loop=False)
    meshes = [build_mesh_edges(q.points, q.triangles) for q in parts_of(name)]
    parts = sum(run(m, x, minv, loop=True) for m in meshes)
    err = np.abs(parts - whole) / np.maximum(np.abs(whole), 1e-2)
    print(f"{name}: max error {err.max():.2e} over {len(x)} points")
    assert np.sum(whole > 1e-2) > len(x) // 4 and err.max() <= TOL


def test_05_convex_open_patch_needs_the_loop_check():
    """The L's caps and outer walls are convex, but from beyond the notch two walls that do not
    touch face the point: two loops, of which silhouette_ltc_evaluate walks one."""
    p, t, _ = l_shape()
    topo, tol = MeshTopology(p, t), default_tol(p)
    axis, sign = np.argmax(np.abs(topo.normal), 1), np.sign(topo.normal.max(1) + topo.normal.min(1))
    bound = np.where(sign > 0, p.max(0)[axis], p.min(0)[axis])
    patch = np.flatnonzero(np.all(p[t][np.arange(len(t)), :, axis] == bound[:, None], 1))
    sub_p, sub_t = p, t[patch]  # the faces on the bounding box: both caps and four walls
    assert is_convex(sub_p, sub_t, tol) and not loop_safe(topo, patch, tol)
    x, minv = np.array([[2.5, 2.5, 0.5]], np.float32), np.eye(3, dtype=np.float32)[None]
    m = build_mesh_edges(sub_p, sub_t)
    loop, triangles = run(m, x, minv, loop=True)[0], run(m, x, minv, loop=False)[0]
    assert triangles > 1e-3 and abs(loop - triangles) > 0.25 * triangles  # one wall of two


def test_06_open_ring_of_front_faces_is_refused():
    """Front faces that ring an open side make two loops even when every two facets touch: the
    check that no point sees the whole rim while some facet faces away refuses the patch."""
    p, t = open_frustum()
    topo, tol = MeshTopology(p, t), default_tol(p)
    assert is_convex(p, t, tol) and not loop_safe(topo, np.arange(len(t)), tol)
    m = build_mesh_edges(p, t)
    x, minv = np.array([[0.0, 0.0, -3.0]], np.float32), np.eye(3, dtype=np.float32)[None]
    loop, triangles = run(m, x, minv, loop=True)[0], run(m, x, minv, loop=False)[0]
    assert triangles > 1e-3 and abs(loop - triangles) > 0.25 * triangles
    parts = convex_parts(p, t)
    whole = sum(run(build_mesh_edges(q.points, q.triangles), x, minv, loop=True)[0] for q in parts)
    assert len(parts) > 1 and abs(whole - triangles) <= TOL * max(triangles, 1e-2)


def test_07_deterministic_and_bounded():
    p, t, _ = ring_of_boxes()
    a, b = convex_parts(p, t), convex_parts(p, t)
    assert [q.faces.tolist() for q in a] == [q.faces.tolist() for q in b]
    with pytest.raises(ValueError):
        convex_parts(p, t, max_parts=len(a) - 1)
    with pytest.raises(ValueError):  # one face flipped: the winding is inconsistent
        convex_parts(p, np.concatenate([t[:1, ::-1], t[1:]]))


@pytest.mark.parametrize("name", SOLIDS)
def test_08_cost_parts_vs_triangles(name):
    """Not a pass/fail figure: CPU time of the per-triangle fallback against the parts."""
    p, t, inside = SOLIDS[name]()
    x, minv = outside_points(np.random.default_rng(47), p, inside, 20_000)
    t0 = time.perf_counter()
    parts = convex_parts(p, t)
    build = time.perf_counter() - t0
    whole, meshes = build_mesh_edges(p, t), [build_mesh_edges(q.points, q.triangles) for q in parts]
    run(whole, x[:8], minv[:8], False), run(meshes[0], x[:8], minv[:8], True)  # compile
    t0 = time.perf_counter()
    run(whole, x, minv, False)
    t1 = time.perf_counter()
    for m in meshes:
        run(m, x, minv, True)
    t2 = time.perf_counter()
    print(f"{name}: {len(t)} triangles, {len(parts)} parts (decomposed in {build:.2f} s); "
          f"{len(x)} points on CPU: per-triangle {t1 - t0:.3f} s, parts {t2 - t1:.3f} s")
