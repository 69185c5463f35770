"""Warps from the unit square to the shapes the path tracer samples (pbrt-v4 ch. A.5)."""

import warp as wp


@wp.func
def luminance(c: wp.vec3) -> float:
    return 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]


@wp.func
def sample_concentric_disk(u1: float, u2: float) -> wp.vec2:
    """Shirley-Chiu map: keeps strata compact, unlike the polar map."""
    a = 2.0 * u1 - 1.0
    b = 2.0 * u2 - 1.0
    if a == 0.0 and b == 0.0:
        return wp.vec2(0.0, 0.0)
    r = float(0.0)
    phi = float(0.0)
    if wp.abs(a) > wp.abs(b):
        r = a
        phi = (wp.pi / 4.0) * (b / a)
    else:
        r = b
        phi = (wp.pi / 2.0) - (wp.pi / 4.0) * (a / b)
    return wp.vec2(r * wp.cos(phi), r * wp.sin(phi))


@wp.func
def sample_cosine_hemisphere(u1: float, u2: float) -> wp.vec3:
    d = sample_concentric_disk(u1, u2)
    z = wp.sqrt(wp.max(0.0, 1.0 - d[0] * d[0] - d[1] * d[1]))
    return wp.vec3(d[0], d[1], z)


@wp.func
def sample_uniform_sphere(u1: float, u2: float) -> wp.vec3:
    z = 1.0 - 2.0 * u1
    r = wp.sqrt(wp.max(0.0, 1.0 - z * z))
    phi = 2.0 * wp.pi * u2
    return wp.vec3(r * wp.cos(phi), r * wp.sin(phi), z)


@wp.func
def sample_uniform_triangle(u1: float, u2: float) -> wp.vec2:
    """Barycentrics (b0, b1) uniform over a triangle (square-root parameterisation)."""
    su = wp.sqrt(u1)
    return wp.vec2(1.0 - su, u2 * su)


@wp.func
def basis_from_normal(n: wp.vec3) -> wp.mat33:
    """Rows (t, b, n): an orthonormal frame around n (Duff et al. 2017), no branches on n."""
    s = wp.where(n[2] >= 0.0, 1.0, -1.0)
    a = -1.0 / (s + n[2])
    b = n[0] * n[1] * a
    t = wp.vec3(1.0 + s * n[0] * n[0] * a, s * b, -s * n[0])
    bt = wp.vec3(b, s + n[1] * n[1] * a, -n[1])
    return wp.mat33(t[0], t[1], t[2], bt[0], bt[1], bt[2], n[0], n[1], n[2])


@wp.func
def power_heuristic(pa: float, pb: float) -> float:
    a = pa * pa
    b = pb * pb
    if a + b <= 0.0:
        return 0.0
    return a / (a + b)
