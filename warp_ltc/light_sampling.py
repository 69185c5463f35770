"""Light sampling for the reference path tracer: one sample/pdf/intersect triple per shape.

Solid-angle sampling for rectangles (Urena et al. 2013) and spheres (cone sampling); uniform
area sampling for disks, cylinders and emitting triangles; the dome by its texture's
luminance. Every `*_pdf` is the exact density of its `*_sample` in solid angle, which MIS needs.
"""

import warp as wp

from usd_scenes.device import LightData
from .sampling import sample_concentric_disk, sample_uniform_sphere, sample_uniform_triangle

INF = float(1.0e30)
# Below this solid angle the spherical-rectangle formulas lose precision; sample by area.
RECT_MIN_SOLID_ANGLE = float(1.0e-5)


@wp.struct
class LightSample:
    wi: wp.vec3  # unit direction from the shading point towards the light
    dist: float  # distance to the sampled point (INF for the dome)
    pdf: float  # solid-angle density; 0 marks an invalid sample
    n: wp.vec3  # light normal at the sample (for triangle lights)


@wp.func
def make_sample(wi: wp.vec3, dist: float, pdf: float, n: wp.vec3) -> LightSample:
    s = LightSample()
    s.wi = wi
    s.dist = dist
    s.pdf = pdf
    s.n = n
    return s


@wp.func
def area_to_solid_angle(p: wp.vec3, q: wp.vec3, nq: wp.vec3, area: float, two_sided: int) -> LightSample:
    d = q - p
    dist2 = wp.dot(d, d)
    dist = wp.sqrt(dist2)
    wi = d / wp.max(dist, 1.0e-30)
    cos_l = -wp.dot(wi, nq)
    if two_sided != 0:
        cos_l = wp.abs(cos_l)
    if cos_l <= 0.0 or dist <= 0.0:
        return make_sample(wi, dist, 0.0, nq)
    return make_sample(wi, dist, dist2 / (cos_l * area), nq)


# --- rectangle ---------------------------------------------------------------------------------


@wp.struct
class SphericalRect:
    o: wp.vec3
    x: wp.vec3
    y: wp.vec3
    z: wp.vec3
    x0: float
    x1: float
    y0: float
    y1: float
    z0: float
    b0: float
    b1: float
    k: float
    S: float


@wp.func
def spherical_rect(light: LightData, p: wp.vec3) -> SphericalRect:
    """Urena et al.'s setup: the rectangle in a frame where it lies in the plane z = z0 < 0."""
    r = SphericalRect()
    w = 2.0 * wp.length(light.ax)
    h = 2.0 * wp.length(light.ay)
    r.x = wp.normalize(light.ax)
    r.y = wp.normalize(light.ay)
    r.z = wp.cross(r.x, r.y)
    d = light.center - light.ax - light.ay - p
    r.x0 = wp.dot(d, r.x)
    r.y0 = wp.dot(d, r.y)
    r.z0 = wp.dot(d, r.z)
    if r.z0 > 0.0:
        r.z0 = -r.z0
        r.z = -r.z
    r.x1 = r.x0 + w
    r.y1 = r.y0 + h
    r.o = p
    v00 = wp.vec3(r.x0, r.y0, r.z0)
    v01 = wp.vec3(r.x0, r.y1, r.z0)
    v10 = wp.vec3(r.x1, r.y0, r.z0)
    v11 = wp.vec3(r.x1, r.y1, r.z0)
    n0 = wp.normalize(wp.cross(v00, v10))
    n1 = wp.normalize(wp.cross(v10, v11))
    n2 = wp.normalize(wp.cross(v11, v01))
    n3 = wp.normalize(wp.cross(v01, v00))
    g0 = wp.acos(wp.clamp(-wp.dot(n0, n1), -1.0, 1.0))
    g1 = wp.acos(wp.clamp(-wp.dot(n1, n2), -1.0, 1.0))
    g2 = wp.acos(wp.clamp(-wp.dot(n2, n3), -1.0, 1.0))
    g3 = wp.acos(wp.clamp(-wp.dot(n3, n0), -1.0, 1.0))
    r.b0 = n0[2]
    r.b1 = n2[2]
    r.k = 2.0 * wp.pi - g2 - g3
    r.S = g0 + g1 - r.k
    if r.z0 > -1.0e-30 * (w + h):  # the point lies in the light's plane
        r.S = 0.0
    return r


@wp.func
def rect_facing(light: LightData, p: wp.vec3) -> bool:
    """One-sided rectangles and disks emit along light.n only."""
    side = wp.dot(p - light.center, light.n)
    return side > 0.0 or (light.two_sided != 0 and side < 0.0)


@wp.func
def rect_sample(light: LightData, p: wp.vec3, u1: float, u2: float) -> LightSample:
    if not rect_facing(light, p):
        return make_sample(light.n, 0.0, 0.0, light.n)
    r = spherical_rect(light, p)
    if r.S < RECT_MIN_SOLID_ANGLE:
        q = light.center + (2.0 * u1 - 1.0) * light.ax + (2.0 * u2 - 1.0) * light.ay
        return area_to_solid_angle(p, q, light.n, 4.0 * wp.length(wp.cross(light.ax, light.ay)), 1)
    au = u1 * r.S + r.k
    fu = (wp.cos(au) * r.b0 - r.b1) / wp.sin(au)
    cu = wp.clamp(wp.sign(fu) / wp.sqrt(fu * fu + r.b0 * r.b0), -1.0, 1.0)
    xu = wp.clamp(-(cu * r.z0) / wp.sqrt(wp.max(1.0 - cu * cu, 1.0e-20)), r.x0, r.x1)
    dd = wp.sqrt(xu * xu + r.z0 * r.z0)
    h0 = r.y0 / wp.sqrt(dd * dd + r.y0 * r.y0)
    h1 = r.y1 / wp.sqrt(dd * dd + r.y1 * r.y1)
    hv = h0 + u2 * (h1 - h0)
    yv = r.y1
    if hv * hv < 1.0 - 1.0e-7:
        yv = hv * dd / wp.sqrt(1.0 - hv * hv)
    q = p + xu * r.x + yv * r.y + r.z0 * r.z
    d = q - p
    dist = wp.length(d)
    return make_sample(d / dist, dist, 1.0 / r.S, light.n)


@wp.func
def rect_intersect(light: LightData, o: wp.vec3, d: wp.vec3) -> float:
    if not rect_facing(light, o):
        return INF
    denom = wp.dot(d, light.n)
    if denom == 0.0:
        return INF
    t = wp.dot(light.center - o, light.n) / denom
    if t <= 0.0:
        return INF
    q = o + t * d - light.center
    if wp.abs(wp.dot(q, light.ax)) > wp.dot(light.ax, light.ax):
        return INF
    if wp.abs(wp.dot(q, light.ay)) > wp.dot(light.ay, light.ay):
        return INF
    return t


@wp.func
def rect_pdf(light: LightData, p: wp.vec3, wi: wp.vec3, t: float) -> float:
    """Density of rect_sample for a direction that hits the light at distance t."""
    r = spherical_rect(light, p)
    if r.S < RECT_MIN_SOLID_ANGLE:
        cos_l = wp.abs(wp.dot(wi, light.n))
        return t * t / (wp.max(cos_l, 1.0e-30) * 4.0 * wp.length(wp.cross(light.ax, light.ay)))
    return 1.0 / r.S


# --- disk ------------------------------------------------------------------------------------


@wp.func
def disk_sample(light: LightData, p: wp.vec3, u1: float, u2: float) -> LightSample:
    if not rect_facing(light, p):
        return make_sample(light.n, 0.0, 0.0, light.n)
    d = sample_concentric_disk(u1, u2) * light.radius
    q = light.center + d[0] * light.ax + d[1] * light.ay
    return area_to_solid_angle(p, q, light.n, wp.pi * light.radius * light.radius, 1)


@wp.func
def disk_intersect(light: LightData, o: wp.vec3, d: wp.vec3) -> float:
    if not rect_facing(light, o):
        return INF
    denom = wp.dot(d, light.n)
    if denom == 0.0:
        return INF
    t = wp.dot(light.center - o, light.n) / denom
    q = o + t * d - light.center
    if t <= 0.0 or wp.dot(q, q) > light.radius * light.radius:
        return INF
    return t


@wp.func
def disk_pdf(light: LightData, p: wp.vec3, wi: wp.vec3, t: float) -> float:
    cos_l = wp.max(wp.abs(wp.dot(wi, light.n)), 1.0e-30)
    return t * t / (cos_l * wp.pi * light.radius * light.radius)


# --- sphere ----------------------------------------------------------------------------------


@wp.func
def sphere_cone(light: LightData, p: wp.vec3) -> wp.vec2:
    """(cos theta_max, 1 - cos theta_max) of the cone the sphere subtends; the second stably."""
    d2 = wp.length_sq(light.center - p)
    r2 = light.radius * light.radius
    if d2 <= r2:
        return wp.vec2(1.0, 0.0)  # inside: a sphere light emits outwards only
    sin2 = r2 / d2
    cos_max = wp.sqrt(1.0 - sin2)
    return wp.vec2(cos_max, sin2 / (1.0 + cos_max))


@wp.func
def sphere_sample(light: LightData, p: wp.vec3, u1: float, u2: float) -> LightSample:
    cone = sphere_cone(light, p)
    axis = light.center - p
    dist_c = wp.length(axis)
    w = axis / wp.max(dist_c, 1.0e-30)
    if cone[1] <= 0.0:
        return make_sample(w, 0.0, 0.0, w)
    one_minus_cos = u1 * cone[1]
    cos_t = 1.0 - one_minus_cos
    sin_t = wp.sqrt(wp.max(0.0, one_minus_cos * (2.0 - one_minus_cos)))
    phi = 2.0 * wp.pi * u2
    tx = wp.normalize(wp.where(wp.abs(w[0]) > 0.9, wp.cross(w, wp.vec3(0.0, 1.0, 0.0)), wp.cross(w, wp.vec3(1.0, 0.0, 0.0))))
    ty = wp.cross(w, tx)
    wi = wp.normalize(cos_t * w + sin_t * (wp.cos(phi) * tx + wp.sin(phi) * ty))
    t = sphere_intersect(light, p, wi)
    if t >= INF:  # the sampled direction grazes the sphere: take the tangent distance
        t = wp.sqrt(wp.max(dist_c * dist_c - light.radius * light.radius, 0.0))
    return make_sample(wi, t, 1.0 / (2.0 * wp.pi * cone[1]), w)


@wp.func
def sphere_intersect(light: LightData, o: wp.vec3, d: wp.vec3) -> float:
    """Entering hit only: the inside of a sphere light does not emit."""
    oc = o - light.center
    b = wp.dot(oc, d)
    c = wp.dot(oc, oc) - light.radius * light.radius
    if c <= 0.0:
        return INF
    # Distance from the centre to the ray, computed without cancellation (pbrt-v4 style).
    perp = oc - b * d
    disc = light.radius * light.radius - wp.dot(perp, perp)
    if disc < 0.0 or b > 0.0:
        return INF
    sq = wp.sqrt(disc)
    q = -b + sq
    t = c / q
    return wp.where(t > 0.0, t, INF)


@wp.func
def sphere_pdf(light: LightData, p: wp.vec3, wi: wp.vec3, t: float) -> float:
    cone = sphere_cone(light, p)
    if cone[1] <= 0.0:
        return 0.0
    return 1.0 / (2.0 * wp.pi * cone[1])


# --- cylinder (lateral surface along local X, emitting outwards) ------------------------------


@wp.func
def cylinder_sample(light: LightData, p: wp.vec3, u1: float, u2: float) -> LightSample:
    phi = 2.0 * wp.pi * u2
    radial = wp.cos(phi) * light.ay + wp.sin(phi) * light.n
    q = light.center + (2.0 * u1 - 1.0) * light.half_length * light.ax + light.radius * radial
    area = 4.0 * wp.pi * light.radius * light.half_length
    return area_to_solid_angle(p, q, radial, area, 0)


@wp.func
def cylinder_intersect(light: LightData, o: wp.vec3, d: wp.vec3) -> float:
    """Entering hit on the lateral surface from outside; the caps neither emit nor block."""
    oc = o - light.center
    ocp = oc - wp.dot(oc, light.ax) * light.ax
    dp = d - wp.dot(d, light.ax) * light.ax
    a = wp.dot(dp, dp)
    b = wp.dot(ocp, dp)
    c = wp.dot(ocp, ocp) - light.radius * light.radius
    disc = b * b - a * c
    if c <= 0.0 or b >= 0.0 or disc < 0.0 or a <= 0.0:
        return INF
    t = c / (-b + wp.sqrt(disc))
    if wp.abs(wp.dot(oc + t * d, light.ax)) > light.half_length:
        return INF
    return t


@wp.func
def cylinder_pdf(light: LightData, p: wp.vec3, wi: wp.vec3, t: float) -> float:
    q = p + t * wi - light.center
    radial = wp.normalize(q - wp.dot(q, light.ax) * light.ax)
    cos_l = wp.max(wp.abs(wp.dot(wi, radial)), 1.0e-30)
    return t * t / (cos_l * 4.0 * wp.pi * light.radius * light.half_length)
