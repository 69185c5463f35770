"""Chiang, Bitterli, Tappan, Burley 2016 hair BSDF, with the semantics of pbrt-v4's HairBxDF.

Local hair frame (used by every func here; `hair_frame` builds it):
  +X  the fibre tangent (root to tip); sin(theta) = w.x, theta in [-90, 90] deg.
  +Z  the part of wo perpendicular to the fibre, i.e. towards the viewer, so phi_o = 90 deg;
  +Y  Z x X. phi = atan2(w.z, w.y).
  h   the signed offset of the hit across the fibre along +Y, over the radius, in [-1, 1]
      (so gamma_o = asin(h) and the R lobe of a hit at h > 0 leaves at phi_o - 2 gamma_o, the
      mirror direction of the cylinder there). warp_hair.curves returns h in this convention.
Any right-handed frame with +X along the tangent works for eval/pdf/sample, as long as h is
measured along Z x X with Z the direction of wo projected on the normal plane.

Values: `hair_bsdf_eval` returns f(wo, wi) * |cos| already, i.e. pbrt's f * AbsCosTheta(wi):
hair has no surface normal, so there is no cosine for the caller to apply. Throughput is
multiplied by eval / pdf. All pdfs are per unit solid angle.
"""

import numpy as np
import warp as wp

from .lobes import COS_MIN, ap, ap_pdf, mat43, mp, mp_log_norm, np_lobe, phi_p, sample_trimmed_logistic

P_MAX = 3  # lobes R, TT, TRT, and the residual p >= 3 (isotropic in phi)
BETA_MIN = 0.01


@wp.struct
class HairMaterial:
    """What a warp:hair material says (host-filled, see `hair_material`)."""
    sigma_a: wp.vec3  # absorption per unit diameter-normalised length (pbrt's sigma_a)
    eta: float
    beta_m: float  # longitudinal roughness, [0.01, 1]
    beta_n: float  # azimuthal roughness, [0.01, 1]
    alpha: float  # cuticle tilt, degrees


@wp.struct
class HairBSDF:
    """Per-hit values: everything that does not depend on wo or wi."""
    h: float
    gamma_o: float
    eta: float
    sigma_a: wp.vec3
    v: wp.vec4  # Mp variance per lobe p = 0..3 (v[3] = v[2])
    log_norm: wp.vec4  # log of Mp's normaliser (+1/v) per lobe
    s: float  # logistic scale of Np
    sin2k: wp.vec3  # sin(2^k alpha), k = 0, 1, 2
    cos2k: wp.vec3


@wp.struct
class HairView:
    """Values that depend on wo as well (shared by eval, pdf and sample)."""
    sin_o: float
    cos_o: float
    phi_o: float
    gamma_t: float
    a: mat43  # A_p, rows p = 0..3
    apdf: wp.vec4  # lobe selection probabilities


@wp.struct
class HairSample:
    wi: wp.vec3
    f: wp.vec3  # f * |cos|, as hair_bsdf_eval(wo, wi)
    pdf: float  # hair_bsdf_pdf(wo, wi): the mixture density the sample was drawn from
    lobe: int  # p of the lobe that was picked


@wp.func
def hair_bsdf_setup(m: HairMaterial, h: float) -> HairBSDF:
    b = HairBSDF()
    b.h = wp.clamp(h, -1.0, 1.0)
    b.gamma_o = wp.asin(b.h)
    b.eta = wp.max(m.eta, 1.0)
    b.sigma_a = wp.max(m.sigma_a, wp.vec3(0.0))
    bm = wp.clamp(m.beta_m, BETA_MIN, 1.0)
    bn = wp.clamp(m.beta_n, BETA_MIN, 1.0)
    # Chiang et al. 2016 eqs. 7 and 8: roughness -> Mp variance and logistic scale.
    v0 = 0.726 * bm + 0.812 * bm * bm + 3.7 * wp.pow(bm, 20.0)
    v0 = v0 * v0
    b.v = wp.vec4(v0, 0.25 * v0, 4.0 * v0, 4.0 * v0)
    b.log_norm = wp.vec4(mp_log_norm(b.v[0]), mp_log_norm(b.v[1]), mp_log_norm(b.v[2]), mp_log_norm(b.v[3]))
    b.s = 0.626657069 * (0.265 * bn + 1.194 * bn * bn + 5.372 * wp.pow(bn, 22.0))
    a = wp.radians(m.alpha)
    b.sin2k = wp.vec3(wp.sin(a), wp.sin(2.0 * a), wp.sin(4.0 * a))
    b.cos2k = wp.vec3(wp.cos(a), wp.cos(2.0 * a), wp.cos(4.0 * a))
    return b


@wp.func
def hair_view(b: HairBSDF, wo: wp.vec3) -> HairView:
    w = HairView()
    w.sin_o = wp.clamp(wo[0], -1.0, 1.0)
    w.cos_o = wp.sqrt(1.0 - w.sin_o * w.sin_o)
    w.phi_o = wp.atan2(wo[2], wo[1])
    # Refraction into the fibre (Bravais): longitudinal angle, then modified index in the plane.
    sin_t = w.sin_o / b.eta
    cos_t = wp.max(wp.sqrt(1.0 - sin_t * sin_t), COS_MIN)
    etap = wp.sqrt(b.eta * b.eta - w.sin_o * w.sin_o) / wp.max(w.cos_o, COS_MIN)
    sin_gt = wp.clamp(b.h / etap, -1.0, 1.0)
    w.gamma_t = wp.asin(sin_gt)
    path = 2.0 * wp.sqrt(1.0 - sin_gt * sin_gt) / cos_t  # chord length, diameters
    T = wp.vec3(wp.exp(-b.sigma_a[0] * path), wp.exp(-b.sigma_a[1] * path), wp.exp(-b.sigma_a[2] * path))
    w.a = ap(w.cos_o, b.eta, b.h, T)
    w.apdf = ap_pdf(w.a)
    return w


@wp.func
def hair_tilt(b: HairBSDF, p: int, sin_o: float, cos_o: float) -> wp.vec2:
    """(sin, |cos|) of theta_o rotated by the cuticle tilt of lobe p: -2a (R), +a (TT), +4a (TRT)."""
    so = sin_o
    co = cos_o
    if p == 0:
        so = sin_o * b.cos2k[1] - cos_o * b.sin2k[1]
        co = cos_o * b.cos2k[1] + sin_o * b.sin2k[1]
    elif p == 1:
        so = sin_o * b.cos2k[0] + cos_o * b.sin2k[0]
        co = cos_o * b.cos2k[0] - sin_o * b.sin2k[0]
    elif p == 2:
        so = sin_o * b.cos2k[2] + cos_o * b.sin2k[2]
        co = cos_o * b.cos2k[2] - sin_o * b.sin2k[2]
    return wp.vec2(so, wp.abs(co))


@wp.func
def hair_lobe(b: HairBSDF, w: HairView, p: int, wi: wp.vec3) -> float:
    """Mp * Np of lobe p at wi (density in solid angle)."""
    sin_i = wp.clamp(wi[0], -1.0, 1.0)
    cos_i = wp.sqrt(1.0 - sin_i * sin_i)
    t = hair_tilt(b, p, w.sin_o, w.cos_o)
    m = mp(cos_i, t[1], sin_i, t[0], b.v[p], b.log_norm[p])
    if p == P_MAX:
        return m / (2.0 * wp.pi)
    return m * np_lobe(wp.atan2(wi[2], wi[1]) - w.phi_o, p, b.s, b.gamma_o, w.gamma_t)


@wp.func
def hair_bsdf_eval_pdf(b: HairBSDF, wo: wp.vec3, wi: wp.vec3) -> wp.vec4:
    """(f * |cos| as RGB, pdf) in one pass: what next-event estimation with MIS needs."""
    w = hair_view(b, wo)
    f = wp.vec3(0.0)
    pdf = float(0.0)
    for p in range(P_MAX + 1):
        l = hair_lobe(b, w, p, wi)
        f += w.a[p] * l
        pdf += w.apdf[p] * l
    return wp.vec4(f[0], f[1], f[2], pdf)


@wp.func
def hair_bsdf_eval(b: HairBSDF, wo: wp.vec3, wi: wp.vec3) -> wp.vec3:
    """f(wo, wi) * |cos| (RGB); see the module docstring."""
    fp = hair_bsdf_eval_pdf(b, wo, wi)
    return wp.vec3(fp[0], fp[1], fp[2])


@wp.func
def hair_bsdf_pdf(b: HairBSDF, wo: wp.vec3, wi: wp.vec3) -> float:
    """Solid-angle density of hair_bsdf_sample(b, wo, ...) at wi."""
    w = hair_view(b, wo)
    pdf = float(0.0)
    for p in range(P_MAX + 1):
        pdf += w.apdf[p] * hair_lobe(b, w, p, wi)
    return pdf


@wp.func
def hair_bsdf_sample(b: HairBSDF, wo: wp.vec3, uc: float, u: wp.vec2) -> HairSample:
    """Draw wi: a lobe by A_p luminance (uc, then reused for Np), theta_i from Mp, phi_i from Np."""
    w = hair_view(b, wo)
    c0 = w.apdf[0]
    c1 = c0 + w.apdf[1]
    c2 = c1 + w.apdf[2]
    p = int(P_MAX)
    lo = c2
    if uc < c0:
        p = 0
        lo = 0.0
    elif uc < c1:
        p = 1
        lo = c0
    elif uc < c2:
        p = 2
        lo = c1
    while p > 0 and w.apdf[p] <= 0.0:  # uc = 1 - ulp can land past a lobe of probability 0
        p -= 1
        lo = lo - w.apdf[p]
    uc = wp.clamp((uc - lo) / wp.max(w.apdf[p], 1.0e-30), 0.0, 1.0)
    # Mp: von Mises-Fisher around the mirror of the tilted theta_o; d = 1 - cos(angle to axis).
    t = hair_tilt(b, p, w.sin_o, w.cos_o)
    v = b.v[p]
    x = u[0] + (1.0 - u[0]) * wp.exp(-2.0 / v)
    d = 2.0
    if x > 0.0:
        d = wp.min(-v * wp.log(x), 2.0)
    cos_a = 1.0 - d
    sin_a = wp.sqrt(wp.max(d * (2.0 - d), 0.0))
    sin_i = wp.clamp(-cos_a * t[0] + sin_a * wp.cos(2.0 * wp.pi * u[1]) * t[1], -1.0, 1.0)
    cos_i = wp.sqrt(1.0 - sin_i * sin_i)
    dphi = 2.0 * wp.pi * uc
    if p < P_MAX:
        dphi = phi_p(p, b.gamma_o, w.gamma_t) + sample_trimmed_logistic(uc, b.s)
    phi_i = w.phi_o + dphi
    r = HairSample()
    r.wi = wp.vec3(sin_i, cos_i * wp.cos(phi_i), cos_i * wp.sin(phi_i))
    r.lobe = p
    f = wp.vec3(0.0)
    pdf = float(0.0)
    for q in range(P_MAX + 1):
        l = hair_lobe(b, w, q, r.wi)
        f += w.a[q] * l
        pdf += w.apdf[q] * l
    r.f = f
    r.pdf = pdf
    return r


@wp.func
def hair_frame(tangent: wp.vec3, wo: wp.vec3) -> wp.mat33:
    """World -> local hair frame (rows X, Y, Z) for a unit tangent and wo (see module doc)."""
    x = wp.normalize(tangent)
    zp = wo - wp.dot(wo, x) * x
    if wp.length_sq(zp) < 1.0e-12:  # wo along the fibre: any normal will do
        zp = wp.cross(x, wp.vec3(1.0, 0.0, 0.0))
        if wp.length_sq(zp) < 1.0e-6:
            zp = wp.cross(x, wp.vec3(0.0, 1.0, 0.0))
    z = wp.normalize(zp)
    y = wp.cross(z, x)
    return wp.mat33(x[0], x[1], x[2], y[0], y[1], y[2], z[0], z[1], z[2])


# ---------------------------------------------------------------- host-side parameter helpers

EUMELANIN_SIGMA_A = np.array([0.419, 0.697, 1.37], np.float32)
PHEOMELANIN_SIGMA_A = np.array([0.187, 0.4, 1.05], np.float32)
HAIR_DEFAULTS = {"eta": 1.55, "beta_m": 0.3, "beta_n": 0.3, "alpha": 2.0, "eumelanin": 1.3, "pheomelanin": 0.0}


def sigma_a_from_concentration(eumelanin: float, pheomelanin: float) -> np.ndarray:
    """RGB absorption of a mix of the two melanins (pbrt-v4 SigmaAFromConcentration)."""
    return (eumelanin * EUMELANIN_SIGMA_A + pheomelanin * PHEOMELANIN_SIGMA_A).astype(np.float32)


def sigma_a_from_reflectance(color, beta_n: float) -> np.ndarray:
    """sigma_a that gives roughly `color` as multiple-scattered albedo (Chiang 2016 eq. 9)."""
    c = np.clip(np.asarray(color, np.float64), 1e-4, 1.0)
    b = float(beta_n)
    denom = 5.969 - 0.215 * b + 2.532 * b**2 - 10.73 * b**3 + 5.574 * b**4 + 0.245 * b**5
    return ((np.log(c) / denom) ** 2).astype(np.float32)


def hair_material(inputs: dict | None = None) -> HairMaterial:
    """HairMaterial from warp:hair inputs with pbrt-v4's precedence: `sigma_a`, else `color`
    (or `reflectance`), else the melanin concentrations (eumelanin 1.3 when none is given)."""
    d = {**HAIR_DEFAULTS, **{k: v for k, v in (inputs or {}).items() if v is not None}}
    m = HairMaterial()
    m.eta, m.beta_m, m.beta_n, m.alpha = float(d["eta"]), float(d["beta_m"]), float(d["beta_n"]), float(d["alpha"])
    if "sigma_a" in d:
        sa = np.broadcast_to(np.asarray(d["sigma_a"], np.float32), (3,))
    elif "color" in d or "reflectance" in d:
        sa = sigma_a_from_reflectance(d.get("color", d.get("reflectance")), m.beta_n)
    else:
        sa = sigma_a_from_concentration(d["eumelanin"], d["pheomelanin"])
    m.sigma_a = wp.vec3(*[float(x) for x in sa])
    return m
