"""The LTC's specular integral corrected by a ratio quadrature over the light (`ltc_ratio`).

An LTC lobe q matches the GGX lobe times Fresnel, p, only up to its table's fitting error, and
that error is largest where a light is small against the lobe or sits in its tail: there the
integral is q's local value, not its whole-lobe shape. Over a light P

    int_P p = (int_P q) (int_P p / int_P q),

and the second factor is estimated from points of P spread by its own size: the clipped
polygon's form-factor vector F (in the LTC's cosine space, where the loop already runs) gives
its centre F / |F| and the half-angle s of the cap of equal |F| (|F| = sin^2 s); the points are
the centre and, for anisotropic lobes, four at s / 2 around it, each mapped to the shading frame
by M (for isotropic lobes the centre alone is nearly as good at a fifth of the cost). The estimate is
blended in by w = (1 - I)(1 - |F|)^2, I = F.z the LTC integral: it is exact for a vanishing
light (w -> 1 and p / q constant across it) and leaves the table's result where the light holds
the whole lobe (I -> 1, |F| -> 1), whose Fresnel-weighted magnitude the tables hold exactly.

Measured by `benchmarks/ltc_tables.py --ratio` on its held-out random polygons (float64
reference), relative error p50 / p90 / p99: isotropic 4.1 / 28.5 / 121 % -> 0.75 / 8.0 / 55 %
(five points: 0.75 / 7.4 / 48 %), anisotropic 6.5 / 50.4 / 204 % -> 2.2 / 38.0 / 97 %
(RESULTS.md, "LTC tables"). Points in the tail of q where p / q is huge would blow a tiny
integral up: the ratio is capped at RATIO_MAX.
"""

import warp as wp

from .ggx import fresnel_schlick, ggx_D, ggx_lambda

RATIO_MAX = 64.0


@wp.func
def ratio_point(M: wp.mat33, det_minv: float, wo: wp.vec3, lambda_o: float, ax: float, ay: float, f0: wp.vec3,
                u: wp.vec3) -> wp.vec4:
    """(p, q) at the shading-frame direction w = M u / |M u| of the unit cosine-space u: p = F(wo . h)
    D G2 / (4 cos_o) (the cosine folded in, per channel), q the LTC's density (u.z / pi) |det M^-1|
    |M u|^3 (the Jacobian of w -> M^-1 w / |M^-1 w|). lambda_o: Smith's Lambda(wo)."""
    v = M * u
    lm = wp.length(v)
    q = wp.max(u[2], 0.0) / wp.pi * det_minv * lm * lm * lm
    wi = v / lm
    if wi[2] <= 0.0:
        return wp.vec4(0.0, 0.0, 0.0, q)
    h = wp.normalize(wo + wi)
    f = ggx_D(h, ax, ay) / (4.0 * wo[2] * (1.0 + lambda_o + ggx_lambda(wi, ax, ay)))
    p = fresnel_schlick(f0, wp.dot(wo, h)) * f
    return wp.vec4(p[0], p[1], p[2], q)


@wp.func
def ltc_ratio(F: wp.vec3, M: wp.mat33, wo: wp.vec3, ax: float, ay: float, f0: wp.vec3, f_spec: wp.vec3) -> wp.vec3:
    """Per-channel factor c for the specular term f_spec * F.z of one light (module doc): F is the
    light's clipped form-factor vector through M^-1, f_spec the tables' Fresnel-weighted
    magnitude, so that the LTC models p as f_spec q. 1 where the light is empty or black."""
    one = wp.vec3(1.0)
    fl = wp.length(F)
    if not (fl > 1.0e-12) or wo[2] <= 0.0:
        return one
    c = F / fl
    fl = wp.min(fl, 1.0)
    w = wp.clamp(1.0 - F[2], 0.0, 1.0) * (1.0 - fl) * (1.0 - fl)
    if w < 1.0e-4:  # a light over (nearly) the whole lobe: the tables' result stands
        return one
    det_minv = 1.0 / wp.abs(wp.determinant(M))
    lambda_o = ggx_lambda(wo, ax, ay)
    pq = ratio_point(M, det_minv, wo, lambda_o, ax, ay, f0, c)
    if wp.abs(ax - ay) > 1.0e-6 * wp.max(ax, ay):
        # An anisotropic ratio varies across the light: four more points at s / 2 from c, where
        # sin^2 s = |F| (cos s = sqrt(1 - |F|), then half angles). For isotropic lobes the centre
        # alone does as well (module doc) at a fifth of the cost.
        cs = wp.sqrt(1.0 - fl)
        ca = wp.sqrt(0.5 * (1.0 + cs))
        sa = wp.sqrt(0.5 * (1.0 - cs))
        t1 = wp.normalize(wp.cross(c, wp.where(wp.abs(c[0]) < 0.9, wp.vec3(1.0, 0.0, 0.0), wp.vec3(0.0, 1.0, 0.0))))
        t2 = wp.cross(c, t1)
        for k in range(4):
            u = ca * c + sa * wp.where(k < 2, t1, t2) * wp.where(k % 2 == 0, 1.0, -1.0)
            if u[2] > 0.0:  # outside the clipped polygon below the cosine-space horizon
                pq += ratio_point(M, det_minv, wo, lambda_o, ax, ay, f0, u)
    out = one
    for i in range(3):
        den = pq[3] * f_spec[i]
        if den > 0.0:
            r = wp.min(pq[i] / den, RATIO_MAX)
            if r == r:  # finite
                out[i] = 1.0 + w * (r - 1.0)
    return out
