"""What every light sampler returns (and a next-event estimate), and the area-to-solid-angle change
of measure."""

import warp as wp

INF = float(1.0e30)


@wp.struct
class LightSample:
    wi: wp.vec3  # unit direction from the shading point towards the light
    dist: float  # distance to the sampled point (INF for the dome)
    pdf: float  # solid-angle density; 0 marks an invalid sample
    n: wp.vec3  # light normal at the sample (for triangle lights)


@wp.struct
class DirectSample:
    """What a path tracer's next-event estimate returns: the MIS-weighted light sample's
    contribution, and traced = 1 where it cast a shadow ray (ray statistics count only those)."""

    L: wp.vec3
    traced: wp.int32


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
