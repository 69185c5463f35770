"""Table parameterisations, shared by the fit, the lookups and the tests.

Isotropic (Heitz 2016): row t, column r of an N x N table,
    sqrt(1 - cos theta_v) = t / (N - 1),   roughness = r / (N - 1),   alpha = roughness^2.
Anisotropic (8^4): index (i, j, k, l),
    alpha_x^ANISO_POWER = i / 7, lambda = j / 7 = (alpha_y / alpha_x)^LAMBDA_POWER,
    sqrt(1 - cos theta_v) = k / 7, phi_v = l / 7 * pi / 2.
ANISO_POWER 0.5 (up to v1.4) is a roughness axis, as the iso table's, and LAMBDA_POWER 0.5 the
square root of the alpha ratio; 1 makes either axis linear in alpha (KT 2022's axes), along
which M's widths grow about linearly. A table stores both in its metadata ("alpha_power",
"lambda_power"), and the lookup reads them from there.
The benchmark and the fit draw their random lobes from one fixed distribution
(`benchmark_alphas`: roughness_x and lambda uniform), whatever the table's axes.
"""

import numpy as np

ALPHA_MIN = 1.0e-4  # same clamp as warp_ltc.ggx and the materials
# The last theta row is grazing (cos = 0), where the lobe is undefined; fit it at this cosine.
COS_MIN = 1.0e-3
ISO_N = 64
ANISO_N = 8
ANISO_POWER = 1.0  # alpha_x axis of the tables fitted now (v1.5; v1.4: 0.5): alpha_x^ANISO_POWER = i / 7
LAMBDA_POWER = 1.0  # their ratio axis (v1.5; v1.4: 0.5): (alpha_y / alpha_x)^LAMBDA_POWER = j / 7


def cos_from_t(t: np.ndarray) -> np.ndarray:
    return np.maximum(1.0 - np.asarray(t, np.float64) ** 2, COS_MIN)


def view_dir(cos_theta: np.ndarray, phi: np.ndarray | float = 0.0) -> np.ndarray:
    """Local-frame view vectors (..., 3) for the given cos(theta_v) and phi_v."""
    c = np.asarray(cos_theta, np.float64)
    s = np.sqrt(np.maximum(1.0 - c * c, 0.0))
    phi = np.broadcast_to(phi, c.shape)
    return np.stack([s * np.cos(phi), s * np.sin(phi), c], axis=-1)


def iso_grid(n: int = ISO_N) -> tuple[np.ndarray, np.ndarray]:
    """(wo (n, n, 3), alpha (n, n)) indexed [t, r]."""
    u = np.arange(n) / (n - 1)
    t, r = np.meshgrid(u, u, indexing="ij")
    return view_dir(cos_from_t(t)), np.maximum(r * r, ALPHA_MIN)


def aniso_alphas(rx: np.ndarray, lam: np.ndarray, power: float = None,
                 lambda_power: float = None) -> tuple[np.ndarray, np.ndarray]:
    """(alpha_x, alpha_y) at table coordinates (rx, lambda) of the axes alpha_x^power = rx and
    (alpha_y / alpha_x)^lambda_power = lambda (defaults: ANISO_POWER, LAMBDA_POWER)."""
    power = ANISO_POWER if power is None else power
    lambda_power = LAMBDA_POWER if lambda_power is None else lambda_power
    ax = np.maximum(np.asarray(rx, np.float64) ** (1.0 / power), ALPHA_MIN)
    return ax, np.maximum(ax * np.asarray(lam, np.float64) ** (1.0 / lambda_power), ALPHA_MIN)


def benchmark_alphas(u: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The random lobes of the benchmark and of the fit: roughness_x = u, sqrt(alpha_y / alpha_x) = v."""
    return aniso_alphas(u, v, power=0.5, lambda_power=0.5)


def rot_z(phi: np.ndarray) -> np.ndarray:
    """Rotations (..., 3, 3) by phi about z: what turns the canonical phi_v = 0 view to phi_v."""
    c, s = np.cos(phi), np.sin(phi)
    r = np.zeros(np.shape(phi) + (3, 3))
    r[..., 0, 0], r[..., 0, 1], r[..., 1, 0], r[..., 1, 1], r[..., 2, 2] = c, -s, s, c, 1.0
    return r


def aniso_grid(n: int = ANISO_N) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(wo (n,n,n,n,3), alpha_x, alpha_y (n,n,n,n)) indexed [i, j, k, l]."""
    u = np.arange(n) / (n - 1)
    rx, lam, t, ph = np.meshgrid(u, u, u, u * (np.pi / 2), indexing="ij")
    ax, ay = aniso_alphas(rx, lam)
    return view_dir(cos_from_t(t), ph), ax, ay
