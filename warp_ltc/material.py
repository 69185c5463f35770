"""UsdPreviewSurface as one BSDF: Lambert diffuse plus Schlick-Fresnel GGX, added without
energy coupling, so that the analytic methods (diffuse form factor + LTC specular) integrate
exactly the same function as the path tracer. Directions are in the local shading frame.

F0 = 0 switches the specular lobe off: Schlick's (1 - cos)^5 term would otherwise reflect at
grazing angles, where an index-matched (ior = 1) surface really reflects nothing. It is also
how a scene asks for a pure Lambertian surface."""

import warp as wp

from usd_scenes.device import MaterialData
from .ggx import ggx_eval, ggx_pdf, ggx_sample, fresnel_schlick
from .lambert import lambert_eval, lambert_pdf, lambert_sample
from .sampling import luminance


@wp.struct
class BSDFSample:
    wi: wp.vec3
    f: wp.vec3  # BSDF value (without the cosine)
    pdf: float  # solid-angle density of the mixture; 0 marks a failed sample


@wp.func
def has_specular(m: MaterialData) -> bool:
    return wp.max(wp.max(m.f0[0], m.f0[1]), m.f0[2]) > 0.0


@wp.func
def specular_probability(m: MaterialData, wo: wp.vec3) -> float:
    """Pick the GGX lobe in proportion to its Fresnel-weighted share, never starving a lobe."""
    if not has_specular(m):
        return 0.0
    s = luminance(fresnel_schlick(m.f0, wo[2]))
    d = luminance(m.diffuse)
    if d <= 0.0:
        return 1.0
    if s <= 0.0:
        return 0.0
    return wp.clamp(s / (s + d), 0.1, 0.9)


@wp.func
def preview_eval(m: MaterialData, wo: wp.vec3, wi: wp.vec3) -> wp.vec3:
    if wo[2] <= 0.0 or wi[2] <= 0.0:
        return wp.vec3(0.0, 0.0, 0.0)
    f = m.diffuse * lambert_eval(wo, wi)
    if has_specular(m):
        h = wp.normalize(wo + wi)
        f += fresnel_schlick(m.f0, wp.dot(wo, h)) * ggx_eval(wo, wi, m.alpha_x, m.alpha_y)
    return f


@wp.func
def preview_pdf(m: MaterialData, wo: wp.vec3, wi: wp.vec3) -> float:
    ps = specular_probability(m, wo)
    return ps * ggx_pdf(wo, wi, m.alpha_x, m.alpha_y) + (1.0 - ps) * lambert_pdf(wo, wi)


@wp.func
def preview_sample(m: MaterialData, wo: wp.vec3, u0: float, u1: float, u2: float) -> BSDFSample:
    s = BSDFSample()
    ps = specular_probability(m, wo)
    if u0 < ps:
        s.wi = ggx_sample(wo, m.alpha_x, m.alpha_y, u1, u2)
    else:
        s.wi = lambert_sample(u1, u2)
    s.pdf = preview_pdf(m, wo, s.wi)
    s.f = preview_eval(m, wo, s.wi)
    return s


@wp.struct
class Bounce:
    wi: wp.vec3  # world direction of the continued path
    weight: wp.vec3  # f cos / pdf
    pdf: float  # for MIS at the next emitter; 0 when the path ends


@wp.func
def preview_bounce(m: MaterialData, wo: wp.vec3, t: wp.vec3, b: wp.vec3, n: wp.vec3, ng: wp.vec3,
                   u0: float, u1: float, u2: float) -> Bounce:
    """Continue a path at a mesh hit (shading frame t, b, n; geometric normal ng): sample the
    BSDF, and end the path (pdf 0) when the sample fails or leaves below the surface."""
    r = Bounce()
    s = preview_sample(m, wo, u0, u1, u2)
    r.wi = s.wi[0] * t + s.wi[1] * b + s.wi[2] * n
    r.pdf = float(0.0)
    r.weight = wp.vec3(0.0)
    if s.pdf > 0.0 and wp.dot(r.wi, ng) > 0.0:
        r.pdf = s.pdf
        r.weight = s.f * (s.wi[2] / s.pdf)
    return r
