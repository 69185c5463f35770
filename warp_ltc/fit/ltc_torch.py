"""LTC distributions in torch: density, sampling, initial guesses and alignment.

An LTC with inverse matrix Minv has density  D(w) = max(z, 0) |det Minv| / (pi |Minv w|^4),
with z = (Minv w)_z, and samples  w = normalize(M c)  for cosine samples c (M = Minv^-1).
"""

import math

import torch


def ltc_density(minv: torch.Tensor, w: torch.Tensor) -> torch.Tensor:
    """minv (B, 3, 3), w (B, N, 3) unit vectors -> (B, N)."""
    v = torch.einsum("bij,bnj->bni", minv, w)
    l2 = (v * v).sum(-1)
    det = torch.linalg.det(minv).abs()[:, None]
    return v[..., 2].clamp(min=0.0) * det / (math.pi * l2 * l2)


def cosine_samples(n_side: int, generator: torch.Generator, dtype=torch.float64) -> torch.Tensor:
    """(n_side^2, 3) jittered-stratified samples of the clamped cosine (Malley's method)."""
    k = torch.arange(n_side * n_side)
    jitter = torch.rand(k.numel(), 2, generator=generator, dtype=dtype)
    u1 = ((k % n_side) + jitter[:, 0]) / n_side
    u2 = ((k // n_side) + jitter[:, 1]) / n_side
    r, phi = torch.sqrt(u1), 2.0 * math.pi * u2
    return torch.stack([r * torch.cos(phi), r * torch.sin(phi), torch.sqrt(1.0 - u1)], -1)


# Median of |x / z| for cosine-distributed directions: a cosine scaled by s has median lateral
# slope s * COS_MEDIAN_SLOPE (a robust spread: GGX's heavy tails inflate variances).
COS_MEDIAN_SLOPE = 0.577


def moment_init(dirs: torch.Tensor) -> torch.Tensor:
    """Forward matrices M (B, 3, 3) of cosines roughly matching each lobe (B, N, 3 samples):
    turned to the mean direction, axes along the principal directions of the spread around it,
    scaled to the median slopes along them."""
    mean = torch.nn.functional.normalize(dirs.mean(1), dim=-1)
    z = (dirs * mean[:, None]).sum(-1, keepdim=True)
    lat = dirs - z * mean[:, None]
    evals, evecs = torch.linalg.eigh(torch.einsum("bni,bnj->bij", lat, lat))
    cols = [mean]
    for e in (evecs[..., 2], evecs[..., 1]):  # largest spread first; the smallest is `mean`
        slope = ((lat * e[:, None]).sum(-1) / z[..., 0].clamp(min=1e-6)).abs()
        slope = torch.where(z[..., 0] > 0, slope, torch.nan).nanmedian(1).values
        cols.insert(-1, (slope / COS_MEDIAN_SLOPE).clamp(1e-4, 1.0)[:, None] * e)
    m = torch.stack(cols, dim=-1)
    flip = torch.where(torch.linalg.det(m) < 0, -1.0, 1.0).to(m.dtype)
    m[..., 1] *= flip[:, None]  # keep det > 0: flipping a column is an LTC ambiguity
    return m


def align(minv: torch.Tensor) -> torch.Tensor:
    """Remove the LTC's rotation/flip ambiguity (Minv ~ Q Minv for Q in O(2) x {1}).

    Returns det > 0 and a symmetric top-left 2x2 block (polar decomposition by the closest
    proper rotation), normalised to unit Frobenius norm. Both are unchanged by conjugation
    with the fold reflections and z-rotations, so aligned neighbours interpolate smoothly.
    """
    minv = minv.clone()
    neg = torch.linalg.det(minv) < 0
    minv[neg, 0, :] *= -1.0  # a flip of the cosine's x axis changes nothing but the sign
    u, _, vh = torch.linalg.svd(minv[:, :2, :2])
    d = torch.linalg.det(u @ vh)
    u = u.clone()
    u[..., 1] *= d[:, None]  # closest proper rotation R = U diag(1, det) V^T
    rot = u @ vh
    minv[:, :2, :] = rot.transpose(1, 2) @ minv[:, :2, :]
    return minv / torch.linalg.matrix_norm(minv)[:, None, None]


def triangular_discrimination(q: torch.Tensor, weight: torch.Tensor, p: torch.Tensor) -> torch.Tensor:
    """Per-cell T(p, q) = int (p - q)^2 / (p + q) = 2 - 4 E_p[q / (p + q)], from samples of p
    with weights (B, N), p and q evaluated at them. Exact for any q of unit mass on the sphere."""
    overlap = (weight * q / (p + q).clamp(min=1e-30)).sum(1) / weight.sum(1)
    return 2.0 - 4.0 * overlap
