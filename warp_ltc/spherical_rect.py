"""Rectangle lights for the path tracer: solid-angle sampling of the spherical rectangle
(Urena, Fajardo, King 2013), its density, and ray intersection."""

import warp as wp

from usd_scenes.device import LightData
from .light_sampling_base import INF, LightSample, area_to_solid_angle, make_sample

# Below this solid angle the spherical-rectangle formulas lose precision; sample by area.
RECT_MIN_SOLID_ANGLE = float(1.0e-5)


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
def plane_hit(light: LightData, o: wp.vec3, d: wp.vec3) -> float:
    """Distance to the plane of a rect or disk light from its emitting side, else INF."""
    if not rect_facing(light, o):
        return INF
    denom = wp.dot(d, light.n)
    if denom == 0.0:
        return INF
    t = wp.dot(light.center - o, light.n) / denom
    return wp.where(t > 0.0, t, INF)


@wp.func
def rect_intersect(light: LightData, o: wp.vec3, d: wp.vec3) -> float:
    t = plane_hit(light, o, d)
    if t >= INF:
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
