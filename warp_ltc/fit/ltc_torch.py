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


def moment_init(dirs: torch.Tensor, weight: torch.Tensor | None = None) -> torch.Tensor:
    """Forward matrices M (B, 3, 3) of cosines roughly matching each lobe's mean and spread.

    A cosine lobe scaled by s has a lateral standard deviation of about s / 2, so the columns
    are the principal axes of the lobe's spread around its mean, scaled by twice its deviations.
    """
    if weight is None:
        weight = torch.ones(dirs.shape[:2], dtype=dirs.dtype, device=dirs.device)
    wn = weight / weight.sum(1, keepdim=True)
    mean = torch.nn.functional.normalize((wn[..., None] * dirs).sum(1), dim=-1)
    lat = dirs - (dirs * mean[:, None]).sum(-1, keepdim=True) * mean[:, None]
    cov = torch.einsum("bn,bni,bnj->bij", wn, lat, lat)
    evals, evecs = torch.linalg.eigh(cov)  # ascending; the smallest is along `mean`
    e1, e2 = evecs[..., 2], evecs[..., 1]
    s1 = (2.0 * evals[:, 2].clamp(min=0).sqrt()).clamp(1e-4, 1.0)
    s2 = (2.0 * evals[:, 1].clamp(min=0).sqrt()).clamp(1e-4, 1.0)
    m = torch.stack([s1[:, None] * e1, s2[:, None] * e2, mean], dim=-1)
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
