"""The three factors of a Chiang et al. 2016 hair lobe: Mp (longitudinal), Ap (attenuation),
Np (azimuthal), plus the exact dielectric Fresnel term and I0 they rest on.

Angles follow d'Eon et al. 2011 / Chiang et al. 2016: theta is the longitudinal angle from the
normal plane (sin theta is the component along the fibre), phi the azimuth in the normal plane,
gamma_o = asin(h) the incidence offset angle across the fibre, gamma_t its refracted partner.
"""

import warp as wp

# Rec. 709 luminance: picks the lobe from an RGB attenuation.
LUMINANCE = wp.constant(wp.vec3(0.2126, 0.7152, 0.0722))
# Cosines are kept at least this large where they divide (theta at +-90 deg, h = +-1).
COS_MIN = wp.constant(1.0e-6)


@wp.func
def log_i0_minus_x(x: float) -> float:
    """log(I0(x)) - x for x >= 0 (Abramowitz & Stegun 9.8.1-2, relative error < 2e-7).

    Subtracting x keeps it finite for x ~ 1e5 (beta_m = 0.01), where I0 itself overflows."""
    if x < 3.75:
        t = (x / 3.75) * (x / 3.75)
        i0 = 1.0 + t * (3.5156229 + t * (3.0899424 + t * (1.2067492 + t * (
            0.2659732 + t * (0.0360768 + t * 0.0045813)))))
        return wp.log(i0) - x
    t = 3.75 / x
    poly = 0.39894228 + t * (0.01328592 + t * (0.00225319 + t * (-0.00157565 + t * (
        0.00916281 + t * (-0.02057706 + t * (0.02635537 + t * (-0.01647633 + t * 0.00392377)))))))
    return wp.log(poly) - 0.5 * wp.log(x)


@wp.func
def mp_log_norm(v: float) -> float:
    """log of d'Eon's normaliser 1 / (2 v sinh(1/v)), plus 1/v (the rest is folded into Mp)."""
    return -wp.log(v) - wp.log(1.0 - wp.exp(-2.0 / v))


@wp.func
def mp(cos_i: float, cos_o: float, sin_i: float, sin_o: float, v: float, log_norm: float) -> float:
    """Longitudinal lobe M_p (d'Eon 2011), normalised so that int M_p cos(theta_i) dtheta_i = 1.

    Evaluated entirely in log space: log I0(a) - a, and a - b - 1/v = -(1 - cos(theta_i +
    theta_o)) / v written through sin(theta_i + theta_o), which has no cancellation at the peak
    where v ~ 5e-5 would otherwise amplify float32 rounding a thousand-fold."""
    a = cos_i * cos_o / v
    c = cos_i * cos_o - sin_i * sin_o  # cos(theta_i + theta_o)
    s = sin_i * cos_o + cos_i * sin_o  # sin(theta_i + theta_o)
    one_minus_c = 1.0 - c
    if c > 0.0:
        one_minus_c = s * s / (1.0 + c)
    return wp.exp(log_norm + log_i0_minus_x(wp.abs(a)) - one_minus_c / v)


@wp.func
def fresnel_dielectric(cos_i: float, eta: float) -> float:
    """Exact unpolarised Fresnel reflectance of a dielectric (from outside, cos_i >= 0)."""
    cos_i = wp.clamp(cos_i, 0.0, 1.0)
    sin2_t = (1.0 - cos_i * cos_i) / (eta * eta)
    if sin2_t >= 1.0:
        return 1.0
    cos_t = wp.sqrt(1.0 - sin2_t)
    r_par = (eta * cos_i - cos_t) / (eta * cos_i + cos_t)
    r_perp = (cos_i - eta * cos_t) / (cos_i + eta * cos_t)
    return 0.5 * (r_par * r_par + r_perp * r_perp)


mat43 = wp.types.matrix(shape=(4, 3), dtype=wp.float32)  # row p: RGB of lobe p


@wp.func
def ap(cos_theta_o: float, eta: float, h: float, T: wp.vec3) -> mat43:
    """Attenuations A_p (rows) for p = 0, 1, 2, and row 3 the residual summing all p >= 3."""
    f = fresnel_dielectric(cos_theta_o * wp.sqrt(wp.max(1.0 - h * h, 0.0)), eta)
    a = mat43()
    a[0] = wp.vec3(f)
    a[1] = (1.0 - f) * (1.0 - f) * T
    a[2] = wp.cw_mul(a[1], T) * f
    fT = T * f
    a3 = wp.cw_mul(a[2], fT)
    # Geometric tail A_3 / (1 - f T); f T -> 1 only with (1 - f)^2 -> 0, so clamp the divisor.
    a[3] = wp.cw_div(a3, wp.max(wp.vec3(1.0) - fT, wp.vec3(1.0e-12)))
    return a


@wp.func
def ap_pdf(a: mat43) -> wp.vec4:
    """Discrete lobe probabilities, proportional to the luminance of A_p."""
    w = wp.vec4(wp.dot(a[0], LUMINANCE), wp.dot(a[1], LUMINANCE),
                wp.dot(a[2], LUMINANCE), wp.dot(a[3], LUMINANCE))
    total = w[0] + w[1] + w[2] + w[3]
    if total <= 0.0:
        return wp.vec4(1.0, 0.0, 0.0, 0.0)
    return w / total


@wp.func
def logistic_cdf(x: float, s: float) -> float:
    return 1.0 / (1.0 + wp.exp(-x / s))


@wp.func
def trimmed_logistic(x: float, s: float) -> float:
    """Logistic density of scale s, renormalised to [-pi, pi]."""
    e = wp.exp(-wp.abs(x) / s)
    return e / (s * (1.0 + e) * (1.0 + e)) / (logistic_cdf(wp.pi, s) - logistic_cdf(-wp.pi, s))


@wp.func
def sample_trimmed_logistic(u: float, s: float) -> float:
    """Inverse CDF of trimmed_logistic; mirrored for u > 1/2 so that both tails keep precision."""
    lo = logistic_cdf(-wp.pi, s)
    k = 1.0 - 2.0 * lo
    uu = wp.min(u, 1.0 - u)
    y = lo + uu * k  # CDF value in the lower half, y <= 1/2
    x = wp.max(-s * wp.log((1.0 - y) / wp.max(y, 1.0e-38)), -wp.pi)
    if u > 0.5:
        x = -x
    return x


@wp.func
def phi_p(p: int, gamma_o: float, gamma_t: float) -> float:
    """Exit azimuth of lobe p relative to the incident one (Chiang eq. 3 / d'Eon)."""
    fp = float(p)
    return 2.0 * fp * gamma_t - 2.0 * gamma_o + fp * wp.pi


@wp.func
def wrap_pi(x: float) -> float:
    """x mod 2 pi into [-pi, pi)."""
    return x - 2.0 * wp.pi * wp.floor((x + wp.pi) / (2.0 * wp.pi))


@wp.func
def np_lobe(phi: float, p: int, s: float, gamma_o: float, gamma_t: float) -> float:
    """Azimuthal lobe N_p: trimmed logistic around Phi(p); density in phi over [-pi, pi]."""
    return trimmed_logistic(wrap_pi(phi - phi_p(p, gamma_o, gamma_t)), s)
