"""Disk, sphere and cylinder lights for the path tracer: sample, pdf and intersect per shape.

Cone (solid-angle) sampling for spheres, uniform area sampling for disks and cylinders.
Every `*_pdf` is the exact density of its `*_sample` in solid angle, which MIS needs.
Rectangles live in spherical_rect.py, triangles and the dome in emitters.py.
"""

import warp as wp

from usd_scenes.device import LightData
from .light_sampling_base import INF, LightSample, area_to_solid_angle, make_sample
from .sampling import sample_concentric_disk
from .spherical_rect import plane_hit, rect_facing

@wp.func
def disk_sample(light: LightData, p: wp.vec3, u1: float, u2: float) -> LightSample:
    if not rect_facing(light, p):
        return make_sample(light.n, 0.0, 0.0, light.n)
    d = sample_concentric_disk(u1, u2) * light.radius
    q = light.center + d[0] * light.ax + d[1] * light.ay
    return area_to_solid_angle(p, q, light.n, wp.pi * light.radius * light.radius, 1)


@wp.func
def disk_intersect(light: LightData, o: wp.vec3, d: wp.vec3) -> float:
    t = plane_hit(light, o, d)
    if t >= INF:
        return INF
    q = o + t * d - light.center
    if wp.dot(q, q) > light.radius * light.radius:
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
