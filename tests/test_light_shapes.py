"""warp_ltc.light_shapes against float64 references: the polygon formula for rect lights, a
contour-integral quadrature for disks (and spheres through their tangent cone), and a surface
quadrature of the clamped cosines for cylinders."""

import numpy as np
import warp as wp
from benchmarks.polygon64 import edge_integral_acos, form_factor_ref

from warp_ltc.light_shapes import cylinder_polygon, disk_polygon, rect_polygon, sphere_polygon
from warp_ltc import shade
from warp_ltc.polygon import ltc_evaluate, polygon_form_factor

wp.init()
RECT, DISK, SPHERE, CYLINDER = 0, 1, 2, 3
# Measured max |error| / max(FF, 0.01) for points >= 0.3 radii from a disk's rim (docstring).
DISK_BOUND = {12: 5e-2, 16: 1.5e-2, 20: 4e-3, 24: 1e-3}


@wp.kernel
def shape_kernel(shape: int, c: wp.array[wp.vec3], a: wp.array[wp.vec3], b: wp.array[wp.vec3],
                 radius: float, two_sided: int, n: int, out: wp.array[float]):
    i = wp.tid()
    if shape == RECT:
        p = rect_polygon(c[i], a[i], b[i], two_sided)
    elif shape == DISK:
        p = disk_polygon(c[i], a[i], b[i], two_sided, n)
    elif shape == SPHERE:
        p = sphere_polygon(c[i], radius, n, 1.0)
    else:
        p = cylinder_polygon(c[i], a[i], radius, n)
    out[i] = polygon_form_factor(p)


def shape_ff(shape, c, a=None, b=None, radius=0.0, two_sided=0, n=0):
    a = c if a is None else a
    b = c if b is None else b
    arr = lambda x: wp.array(np.asarray(x, np.float32), dtype=wp.vec3)
    out = wp.zeros(len(c), dtype=float)
    wp.launch(shape_kernel, len(c), inputs=[shape, arr(c), arr(a), arr(b), radius, two_sided, n, out])
    return out.numpy().astype(np.float64)


def random_frames(rng, count, dmin, dmax):
    """Centres at distances in [dmin, dmax] in random directions, and random orthonormal axes."""
    q, _ = np.linalg.qr(rng.normal(size=(count, 3, 3)))
    c = rng.normal(size=(count, 3))
    c *= rng.uniform(dmin, dmax, (count, 1)) / np.linalg.norm(c, axis=1, keepdims=True)
    return c, q[:, :, 0], q[:, :, 1]


def gauss(a, b, count, panels=1):
    """Composite Gauss-Legendre nodes and weights on [a, b] (arrays of intervals)."""
    x, w = np.polynomial.legendre.leggauss(count)
    e = np.linspace(0, 1, panels + 1)
    s = ((e[:-1, None] + e[1:, None]) / 2 + (e[1:, None] - e[:-1, None]) / 2 * x).ravel()
    ws = ((e[1:, None] - e[:-1, None]) / 2 * w).ravel()
    a, b = np.asarray(a)[..., None], np.asarray(b)[..., None]
    return a + (b - a) * s, (b - a) * ws


def disk_ref(c, ex, ey):
    """|FF| of the disk c + cos t ex + sin t ey clipped at z >= 0: the contour integral of
    (dp x p)_z / |p|^2 / 2 pi along the arc above the horizon, plus its chord on the horizon."""
    amp = np.hypot(ex[:, 2], ey[:, 2])
    tau = np.arctan2(ey[:, 2], ex[:, 2])
    full, none = c[:, 2] >= amp, c[:, 2] <= -amp
    alpha = np.where(full | none, np.pi, np.arccos(np.clip(-c[:, 2] / np.maximum(amp, 1e-300), -1, 1)))
    t, w = gauss(tau - alpha, tau + alpha, 16, panels=64)
    p = c[:, None] + np.cos(t)[..., None] * ex[:, None] + np.sin(t)[..., None] * ey[:, None]
    dp = -np.sin(t)[..., None] * ex[:, None] + np.cos(t)[..., None] * ey[:, None]
    arc = np.sum(w * np.cross(dp, p)[..., 2] / np.sum(p * p, -1), 1)
    ends = [c + np.cos(s)[:, None] * ex + np.sin(s)[:, None] * ey for s in (tau + alpha, tau - alpha)]
    for e in ends:
        e[:, 2] = 0
        e /= np.linalg.norm(e, axis=1, keepdims=True)
    chord = np.where(full, 0.0, edge_integral_acos(*ends))
    return np.where(none, 0.0, np.abs(arc + chord) / (2 * np.pi))


def test_01_rect_is_its_polygon_and_one_sided():
    rng = np.random.default_rng(11)
    c, ex, ey = random_frames(rng, 20_000, 0.2, 5.0)
    ex, ey = ex * rng.uniform(0.1, 2, (len(c), 1)), ey * rng.uniform(0.1, 2, (len(c), 1))
    c, ex, ey = (x.astype(np.float32) for x in (c, ex, ey))
    corners = np.stack([c - ex - ey, c - ex + ey, c + ex + ey, c + ex - ey], 1)  # float32 as in Warp
    ref = np.abs(form_factor_ref(corners))
    front = np.sum(c * np.cross(ex, ey), 1) > 0
    one, two = shape_ff(RECT, c, ex, ey), shape_ff(RECT, c, ex, ey, two_sided=1)
    assert np.max(np.abs(two - ref) / np.maximum(ref, 1e-2)) <= 1e-5
    assert np.all(one[~front] == 0.0) and np.array_equal(one[front], two[front])
    # Positive winding means FF >= 0 up to float32 rounding, the 1e-7 absolute error allowed
    # above (a sliver just above the horizon gave -2e-12); the shading kernel clamps at 0.
    assert np.all(two >= -1e-7) and np.sum(two[~front] > 1e-3) > 1000


def test_02_disk_error_within_annulus_bound():
    """|FF(polygon) - FF(disk)| <= FF of the annulus between the polygon's inner and outer
    circles, which contains their symmetric difference (the weight is non-negative)."""
    rng = np.random.default_rng(12)
    c, ex, ey = random_frames(rng, 1000, 0.05, 6.0)
    ref = disk_ref(c, ex, ey)
    for n in DISK_BOUND:
        s = np.sqrt(2 * np.pi / n / np.sin(2 * np.pi / n))
        ring = disk_ref(c, ex * s, ey * s) - disk_ref(c, ex * s * np.cos(np.pi / n), ey * s * np.cos(np.pi / n))
        err = np.abs(shape_ff(DISK, c, ex, ey, two_sided=1, n=n) - ref)
        assert np.all(err <= ring + 2e-7)


def test_03_disk_relative_error_table():
    rng = np.random.default_rng(13)
    c, ex, ey = random_frames(rng, 4000, 0.05, 6.0)
    nrm = np.cross(ex, ey)
    h = np.sum(c * nrm, 1)
    rim = np.hypot(h, np.linalg.norm(c - h[:, None] * nrm, axis=1) - 1.0)
    ref, far = disk_ref(c, ex, ey), rim >= 0.3
    for n, bound in DISK_BOUND.items():
        err = np.abs(shape_ff(DISK, c, ex, ey, two_sided=1, n=n) - ref) / np.maximum(ref, 1e-2)
        print(f"disk n={n}: max rel error {err[far].max():.2e} (>= 0.3 r from the rim), {err.max():.2e} (all)")
        assert err[far].max() <= bound
    assert np.all(shape_ff(DISK, c, ex, ey, n=16)[h < 0] == 0.0)  # one-sided, from behind


def test_04_sphere_exact_above_horizon_and_as_disk_below():
    rng = np.random.default_rng(14)
    c, _, _ = random_frames(rng, 20_000, 1.05, 8.0)
    d = np.linalg.norm(c, axis=1)
    ff = shape_ff(SPHERE, c, radius=1.0, n=24)
    above = c[:, 2] / d >= 1.0 / d  # the whole cap above: FF = cos(omega) sin^2(sigma)
    exact = c[:, 2] / d / d**2
    assert np.max(np.abs(ff - exact)[above] / np.maximum(exact[above], 1e-2)) <= DISK_BOUND[24]
    k = ~above & (rng.random(len(c)) < 0.2)  # crossing or below: the tangent-cone disk
    t1 = np.cross(c[k], rng.normal(size=(k.sum(), 3)))
    t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
    t2 = np.cross(c[k] / d[k, None], t1)
    rho = (np.sqrt(d[k] ** 2 - 1) / d[k])[:, None]
    ref = disk_ref(c[k] * (1 - 1 / d[k, None] ** 2), t1 * rho, t2 * rho)
    assert np.max(np.abs(ff[k] - ref) / np.maximum(ref, 1e-2)) <= DISK_BOUND[24]
    assert shape_ff(SPHERE, np.array([[0.2, 0.1, 0.3]]), radius=1.0, n=24)[0] == 0.0  # inside


def cylinder_ref(c, ax, radius, nodes=32):
    """|FF| of the front-facing side of a cylinder wholly above the horizon: Gauss-Legendre over
    the front arc and the length of cos_receiver cos_emitter / (pi r^2) dA."""
    out = []
    for ci, ai in zip(c, ax):
        half = np.linalg.norm(ai)
        u = ai / half
        q = -ci - np.dot(-ci, u) * u
        e1 = q / np.linalg.norm(q)
        e2 = np.cross(u, e1)
        if np.linalg.norm(q) <= radius:  # on the axis side of the tangent planes: no side seen
            out.append(0.0)
            continue
        alpha = np.arccos(radius / np.linalg.norm(q))
        phi, wp_ = gauss(-alpha, alpha, nodes, panels=4)
        x, wx = gauss(-half, half, nodes, panels=4)
        m = np.cos(phi)[:, None] * e1 + np.sin(phi)[:, None] * e2  # outward normals
        pts = ci + x[:, None, None] * u + radius * m[None]  # (x, phi, 3)
        r2 = np.sum(pts * pts, -1)
        f = pts[..., 2] * np.maximum(-np.sum(pts * m[None], -1), 0) / (np.pi * r2 * r2)
        out.append(radius * np.einsum("i,j,ij->", wx, wp_, f))
    return np.array(out)


def test_05_cylinder_against_surface_quadrature():
    rng = np.random.default_rng(15)
    c, ax, _ = random_frames(rng, 3000, 1.5, 6.0)
    ax *= rng.uniform(0.2, 2.0, (len(c), 1))
    radius = 0.3
    # Wholly above the horizon: the lowest point of the cylinder's bounding sphere.
    above = c[:, 2] > np.linalg.norm(ax, axis=1) + radius
    c, ax = c[above][:300], ax[above][:300]
    ref = cylinder_ref(c, ax, radius)
    for k, bound in ((4, 1.5e-2), (7, 2.5e-3), (11, 7e-4)):  # as in the docstring
        err = np.abs(shape_ff(CYLINDER, c, ax, radius=radius, n=k) - ref) / np.maximum(ref, 1e-2)
        assert np.all(np.isfinite(err))
        print(f"cylinder k={k}: max rel error {err.max():.2e}")
        assert err.max() <= bound


@wp.kernel
def streamed_kernel(c: wp.array[wp.vec3], a: wp.array[wp.vec3], R: wp.array[wp.mat33], minv: wp.array[wp.mat33],
                    radius: float, k: int, out: wp.array[wp.vec4]):
    i = wp.tid()
    e = shade.cylinder_pair(R[i], minv[i], c[i], a[i], radius, k, True)
    p = cylinder_polygon(c[i], a[i], radius, k)
    out[i] = wp.vec4(e[0], e[3], ltc_evaluate(R[i], p), ltc_evaluate(minv[i], p))


def test_06_streamed_cylinder_equals_its_polygon():
    """shade.cylinder_pair walks cylinder_polygon's vertices without storing them: the same
    integrals, through a rotation and a random LTC matrix, across the horizon too."""
    rng = np.random.default_rng(16)
    n = 2000
    c, ax, _ = random_frames(rng, n, 0.5, 6.0)
    ax *= rng.uniform(0.2, 2.0, (n, 1))
    R, _ = np.linalg.qr(rng.normal(size=(n, 3, 3)))
    minv = (R @ (np.eye(3) + 0.5 * rng.normal(size=(n, 3, 3)))).astype(np.float32)
    arr = lambda x, t: wp.array(np.asarray(x, np.float32), dtype=t)  # noqa: E731
    out = wp.zeros(n, dtype=wp.vec4)
    wp.launch(streamed_kernel, n, inputs=[arr(c, wp.vec3), arr(ax, wp.vec3), arr(R, wp.mat33), arr(minv, wp.mat33),
                                          0.3, 11, out])
    o = out.numpy().astype(np.float64)
    assert np.isfinite(o).all() and (o[:, 2] > 1e-3).sum() > n // 4
    err = np.abs(o[:, :2] - o[:, 2:]) / np.maximum(np.abs(o[:, 2:]), 1e-3)
    assert err.max() < 1e-5, err.max()


@wp.kernel
def cull_pair_kernel(sphere: int, c: wp.array[wp.vec3], a: wp.array[wp.vec3], b: wp.array[wp.vec3], radius: float,
                     fine: wp.array2d[wp.vec3], coarse: wp.array2d[wp.vec3], counts: wp.array2d[int]):
    i = wp.tid()
    g = radius * shade.CULL_GROW
    if sphere != 0:
        p = sphere_polygon(c[i], radius, shade.DISK_VERTS, 1.0)
        q = sphere_polygon(c[i], radius, shade.CULL_VERTS, shade.CULL_GROW)
    else:
        p = disk_polygon(c[i], a[i] * radius, b[i] * radius, 1, shade.DISK_VERTS)
        q = disk_polygon(c[i], a[i] * g, b[i] * g, 1, shade.CULL_VERTS)
    counts[i, 0] = p.n
    counts[i, 1] = q.n
    for k in range(p.n):
        fine[i, k] = p.v[k]
    for k in range(q.n):
        coarse[i, k] = q.v[k]


def test_07_cull_polygon_holds_the_light():
    """shade.cull_polygon's 8-gons hold the 24-gon of every disk and sphere light: each fine
    vertex lies inside every plane through the point and a coarse edge (the hull test's), so
    culling with the coarse hull never drops a part the fine one keeps."""
    rng = np.random.default_rng(7)
    n = 2000
    c, a, b = random_frames(rng, n, 0.05, 20.0)
    radius = 1.3
    for sphere in (0, 1):
        fine = wp.zeros((n, 24), dtype=wp.vec3)
        coarse = wp.zeros((n, 24), dtype=wp.vec3)
        counts = wp.zeros((n, 2), dtype=int)
        arr = lambda x: wp.array(np.asarray(x, np.float32), dtype=wp.vec3)  # noqa: E731
        wp.launch(cull_pair_kernel, n, inputs=[sphere, arr(c), arr(a), arr(b), radius, fine, coarse, counts])
        f, q, k = fine.numpy().astype(np.float64), coarse.numpy().astype(np.float64), counts.numpy()
        seen = 0
        for i in range(n):
            if k[i, 0] == 0:
                assert k[i, 1] == 0, i  # the same facing test
                continue
            assert k[i, 0] == 24 and k[i, 1] == 8, (i, k[i])
            seen += 1
            qi, fi = q[i, :8], f[i, :24]
            planes = np.cross(np.roll(qi, 1, 0), qi)  # plane through the point and coarse edge i-1 -> i
            inward = np.sign(planes @ qi.mean(0))
            side = (planes * inward[:, None]) @ fi.T / (np.linalg.norm(planes, axis=1)[:, None] * np.linalg.norm(fi, axis=1))
            assert side.min() > -1e-6, (sphere, i, side.min())
        assert seen > n // 4
