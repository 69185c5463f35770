"""Float64 numpy references for tests and benchmarks, independent of the Warp code paths.

The GGX lobe here is written again from the formulas (Heitz 2014/2018) on purpose: it checks
warp_ltc.ggx and the fit rather than reusing them. Arrays broadcast over leading axes.
"""

import numpy as np


def _lambda(w, ax, ay):
    z2 = np.maximum(w[..., 2] ** 2, 1e-300)
    a2 = ((ax * w[..., 0]) ** 2 + (ay * w[..., 1]) ** 2) / z2
    return 0.5 * a2 / (1.0 + np.sqrt(1.0 + a2))


def _half_D(wo, wi, ax, ay):
    h = wo + wi
    h = h / np.linalg.norm(h, axis=-1, keepdims=True)
    d = (h[..., 0] / ax) ** 2 + (h[..., 1] / ay) ** 2 + h[..., 2] ** 2
    return np.where(h[..., 2] > 0, 1.0 / (np.pi * ax * ay * d * d), 0.0)


def lobe(wo, wi, ax, ay):
    """D G2 / (4 cos_o), i.e. the BRDF times cos_i; 0 below either horizon. (..., 3) -> (...)."""
    g2 = 1.0 / (1.0 + _lambda(wo, ax, ay) + _lambda(wi, ax, ay))
    ok = (wo[..., 2] > 0) & (wi[..., 2] > 0)
    return np.where(ok, _half_D(wo, wi, ax, ay) * g2 / (4.0 * np.maximum(wo[..., 2], 1e-300)), 0.0)


def sample_lobe(wo, ax, ay, u1, u2):
    """VNDF proposals wi and their weights lobe / pdf = G2 / G1 (0 below the horizon)."""
    v = np.stack([ax * wo[..., 0], ay * wo[..., 1], wo[..., 2]], -1)
    v /= np.linalg.norm(v, axis=-1, keepdims=True)
    lensq = v[..., 0] ** 2 + v[..., 1] ** 2
    inv = np.where(lensq > 0, 1.0 / np.sqrt(np.maximum(lensq, 1e-300)), 0.0)
    t1 = np.stack([np.where(lensq > 0, -v[..., 1] * inv, 1.0), np.where(lensq > 0, v[..., 0] * inv, 0.0),
                   np.zeros_like(lensq)], -1)
    t2 = np.cross(v, t1)
    r, phi = np.sqrt(u1), 2 * np.pi * u2
    p1, p2 = r * np.cos(phi), r * np.sin(phi)
    s = 0.5 * (1 + v[..., 2])
    p2 = (1 - s) * np.sqrt(np.maximum(1 - p1 * p1, 0)) + s * p2
    n = p1[..., None] * t1 + p2[..., None] * t2 + np.sqrt(np.maximum(1 - p1 * p1 - p2 * p2, 0))[..., None] * v
    h = np.stack([ax * n[..., 0], ay * n[..., 1], np.maximum(n[..., 2], 0)], -1)
    h /= np.linalg.norm(h, axis=-1, keepdims=True)
    wi = 2 * (wo * h).sum(-1, keepdims=True) * h - wo
    g1 = 1.0 / (1.0 + _lambda(wo, ax, ay))
    weight = np.where(wi[..., 2] > 0, 1.0 / (1.0 + _lambda(wo, ax, ay) + _lambda(wi, ax, ay)) / g1, 0)
    return wi, weight, h


def lobe_pdf(wo, wi, ax, ay):
    """Density of sample_lobe's wi over the whole sphere: G1(wo) D(h) / (4 cos_o)."""
    g1 = 1.0 / (1.0 + _lambda(wo, ax, ay))
    return g1 * _half_D(wo, wi, ax, ay) / (4.0 * np.maximum(wo[..., 2], 1e-300))


def ltc_density(minv, w):
    """LTC density for Minv (..., 3, 3) at unit w (..., N, 3)."""
    v = np.einsum("...ij,...nj->...ni", minv, w)
    l2 = (v * v).sum(-1)
    det = np.abs(np.linalg.det(minv))[..., None]
    return np.maximum(v[..., 2], 0) * det / (np.pi * l2 * l2)


def ltc_sample(minv, u1, u2):
    r, phi = np.sqrt(u1), 2 * np.pi * u2
    c = np.stack([r * np.cos(phi), r * np.sin(phi), np.sqrt(1 - u1)], -1)
    w = np.einsum("...ij,...nj->...ni", np.linalg.inv(minv), c)
    return w / np.linalg.norm(w, axis=-1, keepdims=True)


def magnitude(wo, ax, ay, n=65536, seed=0):
    """(magnitude, fresnel) per leading index: int lobe, int lobe (1 - cos_d)^5 (MC, float64)."""
    u = np.random.default_rng(seed).random((2, np.shape(ax)[0] if np.ndim(ax) else 1, n))
    wi, wgt, h = sample_lobe(wo[:, None, :], np.reshape(ax, (-1, 1)), np.reshape(ay, (-1, 1)), u[0], u[1])
    s = (1 - np.clip((wo[:, None, :] * h).sum(-1), 0, 1)) ** 5
    return wgt.mean(-1), (wgt * s).mean(-1)


def lobe_l1(minv, wo, ax, ay, n=8192, seed=0, mag=None):
    """int |q - p| over the sphere, q the LTC and p the normalised lobe, by MIS of both
    samplers (the integrand |q - p| / ((q + p) / 2) is bounded by 2). One value per row;
    `mag` (the lobe integrals) is estimated with 4n samples unless given."""
    rng = np.random.default_rng(seed)
    ax, ay = np.reshape(ax, (-1, 1)), np.reshape(ay, (-1, 1))
    u = rng.random((4, len(wo), n // 2))
    wi, _, _ = sample_lobe(wo[:, None, :], ax, ay, u[0], u[1])
    wl = ltc_sample(minv, u[2], u[3])
    if mag is None:
        mag = magnitude(wo, ax[:, 0], ay[:, 0], n=4 * n, seed=seed + 1)[0]
    mag = np.reshape(mag, (-1, 1))
    w = np.concatenate([wi, wl], 1)
    p = lobe_pdf(wo[:, None, :], w, ax, ay)  # density of the first sampler
    f = lobe(wo[:, None, :], w, ax, ay) / mag  # normalised lobe
    q = ltc_density(minv, w)
    return (np.abs(q - f) / (0.5 * (p + q))).mean(-1)
