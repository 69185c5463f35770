"""UsdLux light shapes as spherical polygons seen from a shading point.

Inputs are vectors relative to the shading point (light centre minus point, axis vectors) in
any orthonormal frame; the polygon comes back in that frame. Pass shading-frame vectors (normal
+Z) to feed clip_to_horizon / ltc_evaluate directly, or world vectors and fold the world-to-local
rotation R into the LTC: ltc_evaluate(Minv * R, polygon).

Every polygon is wound positively (counter-clockwise seen from the point, see polygon.py), so
ltc_evaluate returns >= 0. A one-sided light seen from behind returns the empty polygon (n = 0).

Polygons are filled in place (p.v[k] = ...), not through polygon_add: a Polygon passed and
returned by value is copied whole, per vertex.

Curved shapes are polygonised with n vertices (n <= CAPACITY, the caller's choice, e.g. more
for sharp lobes), scaled to the shape's area. Errors against float64 references (tests/
test_light_shapes.py), as max |error| / max(FF, 0.01) over random configurations:
- disk and sphere: at most the form factor of the annulus between the polygon's inner and
  outer circles (a proven bound, tested); measured at points >= 0.3 radii from the rim:
  n = 12: 3.5e-2, 16: 1.1e-2, 20: 2.7e-3, 24: 7.5e-4 (and 1.1e-2 for n = 24 nearer the rim);
- cylinder, k chords per rim arc: k = 4: 1.0e-2, 7: 1.8e-3, 11: 4.6e-4.
"""

import warp as wp

from .polygon import CAPACITY, Polygon, polygon_empty


@wp.func
def rect_polygon(c: wp.vec3, ex: wp.vec3, ey: wp.vec3, two_sided: int) -> Polygon:
    """RectLight: centre c, half-extent vectors ex (local X * width/2) and ey (local Y *
    height/2). It emits towards -(ex x ey), local -Z, and from both faces if two_sided."""
    p = polygon_empty()
    front = wp.dot(c, wp.cross(ex, ey))  # > 0: the point is on the emitting side
    if front == 0.0 or (front < 0.0 and two_sided == 0):
        return p
    if front < 0.0:
        ey = -ey  # seen from behind: mirror the winding
    p.v[0] = c - ex - ey
    p.v[1] = c - ex + ey
    p.v[2] = c + ex + ey
    p.v[3] = c + ex - ey
    p.n = 4
    return p


@wp.func
def disk_polygon(c: wp.vec3, ex: wp.vec3, ey: wp.vec3, two_sided: int, n: int) -> Polygon:
    """DiskLight (or an ellipse): c + cos(t) ex + sin(t) ey, ex and ey the radius vectors along
    local X and Y. Emits towards -(ex x ey) like rect_polygon. n regular vertices, area-matched."""
    p = polygon_empty()
    front = wp.dot(c, wp.cross(ex, ey))
    if front == 0.0 or (front < 0.0 and two_sided == 0):
        return p
    step = 2.0 * wp.pi / float(n)
    scale = wp.sqrt(step / wp.sin(step))  # n/2 sin(step) s^2 = pi: the disk's area
    u = ex * scale
    w = ey * scale
    if front > 0.0:
        w = -w  # clockwise in (ex, ey), as rect_polygon: counter-clockwise from the point
    cs = wp.cos(step)
    sn = wp.sin(step)
    p.n = wp.min(n, CAPACITY)
    for k in range(p.n):
        p.v[k] = c + u
        u_next = cs * u + sn * w  # rotate the (u, w) pair by one step
        w = cs * w - sn * u
        u = u_next
    return p


@wp.func
def sphere_polygon(c: wp.vec3, radius: float, n: int, grow: float) -> Polygon:
    """SphereLight: the visible cap is bounded by the circle where the tangent cone from the
    point touches the sphere, so the sphere integrates as that disk, facing the point (its
    radius times `grow`: 1 but for culling polygons)."""
    d2 = wp.dot(c, c)
    r2 = radius * radius
    if d2 <= r2:
        return polygon_empty()  # the point is inside the light
    a = c / wp.sqrt(d2)
    # t1, t2 with t1 x t2 = a: a branchless orthonormal basis (Duff et al. 2017).
    sign = 1.0
    if a[2] < 0.0:
        sign = -1.0
    s = -1.0 / (sign + a[2])
    b = a[0] * a[1] * s
    t1 = wp.vec3(1.0 + sign * a[0] * a[0] * s, sign * b, -sign * a[0])
    t2 = wp.vec3(b, sign + a[1] * a[1] * s, -a[1])
    rho = radius * wp.sqrt((d2 - r2) / d2)  # the circle's radius; it sits at c (1 - r2 / d2)
    return disk_polygon(c * (1.0 - r2 / d2), t1 * (rho * grow), t2 * (rho * grow), 0, n)


@wp.func
def cylinder_polygon(c: wp.vec3, ax: wp.vec3, radius: float, k: int) -> Polygon:
    """CylinderLight: centre c, ax = half-length vector along the axis (local X * length/2).
    The side emits outwards, the caps not at all. The cylinder is convex, so what is seen is its
    front-facing side: two tangent generators joined by the front arcs of the two rims, each arc
    in k chords (2 k + 2 vertices). Points within the radius of the axis line see no side."""
    p = polygon_empty()
    u = wp.normalize(ax)
    q = -c - wp.dot(-c, u) * u  # the point's radial offset from the axis
    rho = wp.length(q)
    if rho <= radius:
        return p
    e1 = q / rho
    e2 = wp.cross(u, e1)
    alpha = wp.acos(radius / rho)  # front arc half-angle: cos(phi) > radius / rho
    step = 2.0 * alpha / float(k)
    # Interior arc vertices sit further out so that the chords match the arc's area; the two
    # ends stay on the tangent generators.
    r_in = radius * wp.sqrt(step / wp.sin(step))
    p.n = wp.min(2 * k + 2, CAPACITY)
    for i in range(k + 1):  # rim at +ax, phi from +alpha down to -alpha; rim at -ax, back up
        phi = alpha - step * float(i)
        r = wp.where(i == 0 or i == k, radius, r_in)
        w = r * (wp.cos(phi) * e1 + wp.sin(phi) * e2)
        if i < p.n:
            p.v[i] = c + ax + w
        if 2 * k + 1 - i < p.n:
            p.v[2 * k + 1 - i] = c - ax + w  # the same phi on the other rim, in reverse order
    return p
