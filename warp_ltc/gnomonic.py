"""The gnomonic projection of directions about a light (visibility.py, step 3): directions w
map to the plane w.d = 1, so great circles become lines, a spherical polygon inside the light's
cone a convex plane polygon, and a plane through the shading point a half-plane.
"""

import warp as wp

from .polygon import Polygon, cross_precise

wp.set_module_options({"enable_backward": False})


@wp.struct
class GnomonicFrame:
    d: wp.vec3  # projection axis: the plane is w.d = 1
    e1: wp.vec3  # plane coordinates (u, v) = (w.e1, w.e2) / w.d
    e2: wp.vec3
    cos_min: float  # min over light vertices of cos(w, d)



@wp.func
def min_cos(light: Polygon, d: wp.vec3) -> float:
    c = float(1.0)
    for i in range(light.n):
        c = wp.min(c, wp.dot(wp.normalize(light.v[i]), d))
    return c


@wp.func
def gnomonic_frame(light: Polygon) -> GnomonicFrame:
    """Axis: the normalised sum of the unit vertex directions; for thin wide lights, where that
    can leave a vertex behind the plane, the sum of the unit inward edge normals, which has
    d.v >= 0 for every vertex of any convex polygon."""
    f = GnomonicFrame()
    s = wp.vec3(0.0)
    t = wp.vec3(0.0)
    a = light.v[light.n - 1]
    for i in range(light.n):
        b = light.v[i]
        s += wp.normalize(b)
        n = cross_precise(b, a)
        ln = wp.length(n)
        if ln > 0.0:
            t += n / ln
        a = b
    d = wp.normalize(s)
    c = min_cos(light, d)
    if c < 0.25 and wp.length(t) > 0.0:
        d2 = wp.normalize(t)
        c2 = min_cos(light, d2)
        if c2 > c:
            d = d2
            c = c2
    # t1 x t2 = d, branchless (Duff et al. 2017); (e1, e2) = (t2, t1) so that positively wound
    # polygons (counter-clockwise seen from the point, looking along d) have positive area.
    sign = wp.where(d[2] < 0.0, -1.0, 1.0)
    q = -1.0 / (sign + d[2])
    bq = d[0] * d[1] * q
    f.d = d
    f.e2 = wp.vec3(1.0 + sign * d[0] * d[0] * q, sign * bq, -sign * d[0])
    f.e1 = wp.vec3(bq, sign + d[1] * d[1] * q, -d[1])
    f.cos_min = c
    return f


@wp.func
def gnomonic(f: GnomonicFrame, w: wp.vec3) -> wp.vec2:
    wd = wp.dot(w, f.d)
    return wp.vec2(wp.dot(w, f.e1) / wd, wp.dot(w, f.e2) / wd)


@wp.func
def reproject(f: GnomonicFrame, p: wp.vec2) -> wp.vec3:
    return f.d + p[0] * f.e1 + p[1] * f.e2


@wp.func
def plane_line(f: GnomonicFrame, n: wp.vec3) -> wp.vec3:
    """The half-space n.w >= 0 (a plane through the point) as a unit half-plane on w.d = 1.
    A plane parallel to the projection plane is everything ((0, 0, 1)) or nothing ((0, 0, -1))
    on the side w.d > 0."""
    l = wp.vec3(wp.dot(n, f.e1), wp.dot(n, f.e2), wp.dot(n, f.d))
    r = wp.sqrt(l[0] * l[0] + l[1] * l[1])
    if r <= 1.0e-12 * wp.abs(l[2]) or r == 0.0:
        return wp.vec3(0.0, 0.0, wp.where(l[2] >= 0.0, 1.0, -1.0))
    return l / r
