"""Anisotropic GGX microfacet reflection, shared by the renderers and the LTC fit.

Local shading frame: normal along +Z, tangent along +X, alpha_x along the tangent.
G2 is the height-correlated Smith term (Heitz 2014, eq. 99); sampling draws visible normals
(Heitz 2018, "Sampling the GGX Distribution of Visible Normals").
"""

import warp as wp

ALPHA_MIN = 1.0e-4
# Cosines below this are treated as grazing: Lambda is evaluated at this cosine instead.
COS_EPS = 1.0e-7


@wp.func
def ggx_D(h: wp.vec3, ax: float, ay: float) -> float:
    """Normal distribution D(h) of anisotropic GGX."""
    if h[2] <= 0.0:
        return 0.0
    x = h[0] / ax
    y = h[1] / ay
    d = x * x + y * y + h[2] * h[2]
    return 1.0 / (wp.pi * ax * ay * d * d)


@wp.func
def ggx_lambda(w: wp.vec3, ax: float, ay: float) -> float:
    """Smith Lambda(w); written as a2 / (2 (1 + sqrt(1 + a2))) so it stays exact for small a2."""
    z2 = wp.max(w[2] * w[2], COS_EPS * COS_EPS)
    a2 = (ax * ax * w[0] * w[0] + ay * ay * w[1] * w[1]) / z2
    return 0.5 * a2 / (1.0 + wp.sqrt(1.0 + a2))


@wp.func
def ggx_G1(w: wp.vec3, ax: float, ay: float) -> float:
    return 1.0 / (1.0 + ggx_lambda(w, ax, ay))


@wp.func
def ggx_G2(wo: wp.vec3, wi: wp.vec3, ax: float, ay: float) -> float:
    """Height-correlated masking-shadowing for reflection."""
    return 1.0 / (1.0 + ggx_lambda(wo, ax, ay) + ggx_lambda(wi, ax, ay))


@wp.func
def ggx_eval(wo: wp.vec3, wi: wp.vec3, ax: float, ay: float) -> float:
    """BRDF D G2 / (4 cos_o cos_i) without Fresnel; 0 outside the upper hemisphere."""
    if wo[2] <= 0.0 or wi[2] <= 0.0:
        return 0.0
    h = wp.normalize(wo + wi)
    return ggx_D(h, ax, ay) * ggx_G2(wo, wi, ax, ay) / (4.0 * wo[2] * wi[2])


@wp.func
def ggx_sample_vndf(wo: wp.vec3, ax: float, ay: float, u1: float, u2: float) -> wp.vec3:
    """A visible normal h for view wo (wo[2] > 0), drawn with density D_wo(h)."""
    vh = wp.normalize(wp.vec3(ax * wo[0], ay * wo[1], wp.max(wo[2], 0.0)))
    lensq = vh[0] * vh[0] + vh[1] * vh[1]
    t1 = wp.vec3(1.0, 0.0, 0.0)
    if lensq > 1.0e-14:
        t1 = wp.vec3(-vh[1], vh[0], 0.0) / wp.sqrt(lensq)
    t2 = wp.cross(vh, t1)
    r = wp.sqrt(u1)
    phi = 2.0 * wp.pi * u2
    p1 = r * wp.cos(phi)
    p2 = r * wp.sin(phi)
    s = 0.5 * (1.0 + vh[2])
    p2 = (1.0 - s) * wp.sqrt(wp.max(1.0 - p1 * p1, 0.0)) + s * p2
    nh = p1 * t1 + p2 * t2 + wp.sqrt(wp.max(1.0 - p1 * p1 - p2 * p2, 0.0)) * vh
    return wp.normalize(wp.vec3(ax * nh[0], ay * nh[1], wp.max(nh[2], 1.0e-7)))


@wp.func
def reflect(wo: wp.vec3, h: wp.vec3) -> wp.vec3:
    return 2.0 * wp.dot(wo, h) * h - wo


@wp.func
def ggx_sample(wo: wp.vec3, ax: float, ay: float, u1: float, u2: float) -> wp.vec3:
    """A reflected direction wi; it may point below the horizon (then its weight is 0)."""
    return reflect(wo, ggx_sample_vndf(wo, ax, ay, u1, u2))


@wp.func
def ggx_pdf(wo: wp.vec3, wi: wp.vec3, ax: float, ay: float) -> float:
    """Solid-angle density of ggx_sample: G1(wo) D(h) / (4 cos_o)."""
    if wo[2] <= 0.0 or wi[2] <= 0.0:
        return 0.0
    h = wp.normalize(wo + wi)
    return ggx_G1(wo, ax, ay) * ggx_D(h, ax, ay) / (4.0 * wo[2])


@wp.func
def fresnel_schlick(f0: wp.vec3, cos_theta: float) -> wp.vec3:
    m = wp.clamp(1.0 - cos_theta, 0.0, 1.0)
    m5 = m * m * m * m * m
    return f0 + (wp.vec3(1.0) - f0) * m5
