"""Spherical polygons in the local shading frame (normal +Z): Lambert's form factor, exact
horizon clipping and LTC evaluation (Heitz et al. 2016, "Real-Time Polygonal-Light Shading with
Linearly Transformed Cosines").

Vertices are directions from the shading point and need not be unit length: every formula
here is invariant to scaling a vertex by a positive factor, so polygons are never normalised.

Winding. A polygon integrates positive when it winds counter-clockwise as seen from the
shading point, i.e. its right-hand normal (v1 - v0) x (v2 - v0) faces the shading point, like
a front face. Mesh triangles with outward normals are therefore positive where they face the
point. `light_shapes` always returns positively wound polygons. For a polygon of unknown
winding take abs() of the result for a two-sided light and max(0, .) for a one-sided one.

Clipping assumes the polygon lies in an open hemisphere (true for any planar polygon and any
convex body seen from outside), so that each piece of horizon between an exit and the next
entry is the shorter great-circle arc.

Precision. The functions are generic (Warp generics): the renderer instantiates them with the
float32 Polygon and ClippedLoop, and benchmarks.stress with Polygon64 and ClippedLoop64, which
makes a float64 evaluation of the very same code the ground truth for the float32 one.
Literals are therefore written type(x)(c), so that they take the type of the data.
"""

from typing import Any

import warp as wp

MAX_VERTS = 16  # polygons of this many vertices, of any shape, clip exactly into CAPACITY
CAPACITY = 24  # clipping adds one vertex per below-horizon run: at most 16 + 8
# Cross products in float64 (products of float32 are exact there): the edge integral then
# matches a float64 evaluation of the same float32 vertices to 1e-6 relative even for nearly
# parallel or antiparallel vertices, where a float32 cross product cancels.
PRECISE_CROSS = True
TWO_PI = 6.283185307179586  # as a float64 literal: 2 * wp.pi would be rounded to float32 first

Vertices = wp.types.matrix(shape=(CAPACITY, 3), dtype=wp.float32)
Vertices64 = wp.types.matrix(shape=(CAPACITY, 3), dtype=wp.float64)


@wp.struct
class Polygon:
    v: Vertices  # rows 0..n-1 are the vertices, in order
    n: wp.int32


@wp.struct
class Polygon64:
    """Polygon in float64: the ground-truth instantiation of this module's functions."""

    v: Vertices64
    n: wp.int32


@wp.struct
class ClippedLoop:
    """Running Lambert integral of a closed loop clipped at the horizon, fed one edge at a time
    in loop order: clipping and integration with no vertex storage (see clipped_loop_edge)."""

    sum: wp.float64  # sum of edge integrals so far; float64 as the terms cancel for small FF
    exit: wp.vec3  # last point where the loop went below the horizon
    first_entry: wp.vec3  # an entry seen before any exit; closed against the last exit
    has_exit: wp.int32
    has_first_entry: wp.int32


@wp.struct
class ClippedLoop64:
    sum: wp.float64
    exit: wp.vec3d
    first_entry: wp.vec3d
    has_exit: wp.int32
    has_first_entry: wp.int32


@wp.struct
class ClippedLoopVec:
    """ClippedLoop that also sums the whole form-factor vector (clipped_loop_vector), whose
    direction and length warp_ltc.ltc_ratio takes as the clipped polygon's centre and size."""

    sum: wp.float64
    vec: wp.vec3  # 2 pi x the form-factor vector so far (its z is `sum`, kept in float64)
    exit: wp.vec3
    first_entry: wp.vec3
    has_exit: wp.int32
    has_first_entry: wp.int32


@wp.func
def polygon_empty() -> Polygon:
    return Polygon()  # zero-initialised: n = 0


@wp.func
def polygon_empty(like: wp.vec3) -> Polygon:
    """The empty polygon for vertices of like's type (this float32 one, or the float64 overload)."""
    return Polygon()


@wp.func
def polygon_empty(like: wp.vec3d) -> Polygon64:
    return Polygon64()


@wp.func
def polygon_add(p: Any, x: Any):
    """Append a vertex; vertices beyond CAPACITY are dropped."""
    q = p
    if q.n < CAPACITY:
        q.v[q.n] = x
        q.n = q.n + 1
    return q


@wp.func
def polygon_triangle(a: wp.vec3, b: wp.vec3, c: wp.vec3) -> Polygon:
    return polygon_add(polygon_add(polygon_add(polygon_empty(), a), b), c)


@wp.func
def cross_precise(a: Any, b: Any):
    if wp.static(PRECISE_CROSS):
        ax, ay, az = wp.float64(a[0]), wp.float64(a[1]), wp.float64(a[2])
        bx, by, bz = wp.float64(b[0]), wp.float64(b[1]), wp.float64(b[2])
        return type(a)(type(a[0])(ay * bz - az * by), type(a[0])(az * bx - ax * bz), type(a[0])(ax * by - ay * bx))
    else:
        return wp.cross(a, b)


@wp.func
def edge_integral_vec(v1: Any, v2: Any):
    """theta * unit normal of the great arc v1 -> v2 (the edge's share of 2 pi x the form-factor
    vector). theta = atan2(|c|, v1.v2) and theta/|c| stay exact as theta -> 0 and theta -> pi,
    where acos(x)/sqrt(1 - x^2) loses all precision."""
    c = cross_precise(v2, v1)
    s = wp.length(c)
    if s == 0.0:
        return c  # the zero vector
    return c * (wp.atan2(s, wp.dot(v1, v2)) / s)


@wp.func
def edge_integral(v1: Any, v2: Any):
    """The z component of edge_integral_vec: this edge's term of 2 pi x the form factor."""
    c = cross_precise(v2, v1)
    s = wp.length(c)
    if s == 0.0:
        return s
    return c[2] * (wp.atan2(s, wp.dot(v1, v2)) / s)


@wp.func
def horizon_point(a: Any, b: Any):
    """Where the great arc a -> b meets z = 0, for a and b on opposite sides (or on it)."""
    if a[2] == 0.0:
        return a
    if b[2] == 0.0:
        return b
    # |b.z| a + |a.z| b has z = 0 and positive weights, so it lies on the arc; no division.
    # In float64: for an edge passing close to the shading point the two terms cancel.
    wa, wb = wp.float64(wp.abs(b[2])), wp.float64(wp.abs(a[2]))
    hx = wa * wp.float64(a[0]) + wb * wp.float64(b[0])
    hy = wa * wp.float64(a[1]) + wb * wp.float64(b[1])
    # The weights are products of coordinates, so h can be tiny (a polygon grazing the
    # horizon): then rescale it, still in float64, by a power of two (exact, no rounding).
    m = wp.max(wp.abs(hx), wp.abs(hy))
    if m > wp.float64(0.0) and m < wp.float64(1.0e-8):
        k = wp.pow(wp.float64(2.0), -wp.floor(wp.log2(m)))
        hx = hx * k
        hy = hy * k
    return type(a)(type(a[0])(hx), type(a[0])(hy), type(a[0])(0.0))


@wp.func
def clip_to_horizon(p: Any):
    """Sutherland-Hodgman against z >= 0. Vertices on the horizon are kept and add no crossing,
    so touching polygons gain no duplicate vertices."""
    q = p
    q.n = 0
    if p.n == 0:
        return q
    a = p.v[p.n - 1]
    for i in range(p.n):
        b = p.v[i]
        if a[2] >= 0.0:
            q = polygon_add(q, a)
        if (a[2] > 0.0 and b[2] < 0.0) or (a[2] < 0.0 and b[2] > 0.0):
            q = polygon_add(q, horizon_point(a, b))
        a = b
    return q


@wp.func
def clipped_loop_begin() -> ClippedLoop:
    return ClippedLoop()  # zero-initialised: no edges, no exit, no entry


@wp.func
def clipped_loop_begin(like: wp.vec3) -> ClippedLoop:
    """The loop for vertices of like's type (this float32 one, or the float64 overload)."""
    return ClippedLoop()


@wp.func
def clipped_loop_begin(like: wp.vec3d) -> ClippedLoop64:
    return ClippedLoop64()


@wp.func
def clipped_loop_vec_begin() -> ClippedLoopVec:
    return ClippedLoopVec()


@wp.func
def loop_add(acc: ClippedLoop, a: wp.vec3, b: wp.vec3) -> ClippedLoop:
    """Add the great arc a -> b (wholly above the horizon) to the running sums."""
    r = acc
    r.sum = r.sum + wp.float64(edge_integral(a, b))
    return r


@wp.func
def loop_add(acc: ClippedLoop64, a: wp.vec3d, b: wp.vec3d) -> ClippedLoop64:
    r = acc
    r.sum = r.sum + wp.float64(edge_integral(a, b))
    return r


@wp.func
def loop_add(acc: ClippedLoopVec, a: wp.vec3, b: wp.vec3) -> ClippedLoopVec:
    r = acc
    e = edge_integral_vec(a, b)
    r.sum = r.sum + wp.float64(e[2])
    r.vec = r.vec + e
    return r


@wp.func
def clipped_loop_edge(acc: Any, a: Any, b: Any):
    """Add edge a -> b of the loop clipped to z >= 0: its part above the horizon, plus the
    horizon arc from the previous exit when the edge comes back up."""
    r = acc
    if a[2] >= 0.0 and b[2] >= 0.0:
        r = loop_add(r, a, b)
    elif a[2] >= 0.0:
        h = horizon_point(a, b)
        r = loop_add(r, a, h)
        r.exit = h
        r.has_exit = 1
    elif b[2] >= 0.0:
        h = horizon_point(a, b)
        r = loop_add(r, h, b)
        if r.has_exit != 0:
            r = loop_add(r, r.exit, h)
        else:
            r.first_entry = h
            r.has_first_entry = 1
    return r


@wp.func
def clipped_loop_end(acc: Any):
    """The clipped loop's form factor (cosine-weighted solid angle / pi), in the vertices' type."""
    s = acc.sum
    if acc.has_first_entry != 0 and acc.has_exit != 0:
        s = s + wp.float64(edge_integral(acc.exit, acc.first_entry))
    return type(acc.exit[0])(s / wp.float64(TWO_PI))


@wp.func
def clipped_loop_vector(acc: ClippedLoopVec) -> wp.vec3:
    """The clipped loop's form-factor vector F: F.z is clipped_loop_end's form factor, |F| in
    [0, 1] its size (1: the whole hemisphere) and F / |F| its centre, horizon arcs included."""
    v = acc.vec
    if acc.has_first_entry != 0 and acc.has_exit != 0:
        v = v + edge_integral_vec(acc.exit, acc.first_entry)
    f = v / float(TWO_PI)
    f[2] = clipped_loop_end(acc)
    return f


@wp.func
def direction(v: Any):
    """v, or v scaled by a power of two into [1, 2) when it is tiny or huge. Only directions matter to
    the integral; the scaling is exact, so it costs no precision, and it keeps the cross
    products of tiny or huge polygons (1e-4 across, or 1e4 away) clear of float32 underflow
    and overflow."""
    m = wp.max(wp.max(wp.abs(v[0]), wp.abs(v[1])), wp.abs(v[2]))
    # Edge terms square cross products, i.e. take v to the 4th power: safe for m in
    # [1e-8, 1e8], so the common case costs one comparison and no transcendental.
    if m == 0.0 or (m > 1.0e-8 and m < 1.0e8):
        return v
    return v * wp.pow(type(m)(2.0), -wp.floor(wp.log2(m)))


@wp.func
def ltc_evaluate(Minv: Any, p: Any):
    """Integral of the LTC distribution with inverse matrix Minv over polygon p: transform the
    vertices by Minv, clip at the horizon, apply Lambert's formula. Flip the sign if
    det(Minv) < 0 (a mirroring transform reverses the winding)."""
    if p.n < 3:
        return type(Minv[0, 0])(0.0)
    a = direction(Minv * p.v[p.n - 1])
    acc = clipped_loop_begin(a)
    for i in range(p.n):
        b = direction(Minv * p.v[i])
        acc = clipped_loop_edge(acc, a, b)
        a = b
    return clipped_loop_end(acc)


@wp.func
def polygon_form_factor(p: Any):
    """Lambert: the cosine-weighted solid angle / pi of p clipped to the upper hemisphere."""
    return ltc_evaluate(wp.identity(n=3, dtype=type(p.v[0, 0])), p)


@wp.func
def polygon_form_factor_vector(p: Any):
    """Unclipped form-factor vector F (Heitz 2017): F.z is the form factor when p is wholly
    above the horizon, |F| is that of p's equivalent sphere cap."""
    f = p.v[0] * type(p.v[0, 0])(0.0)
    if p.n < 3:
        return f
    a = p.v[p.n - 1]
    for i in range(p.n):
        b = p.v[i]
        f = f + edge_integral_vec(a, b)
        a = b
    return f / type(p.v[0, 0])(TWO_PI)
