"""Isotropic GGX LTC table, 64 x 64 in Heitz 2016's parameterisation (see grid.py).

Objective: the triangular discrimination  T(p, q) = int (p - q)^2 / (p + q)  between the
normalised GGX lobe p and the LTC q, rather than Heitz's L3 error. T weights squared
*relative* errors by the lobe's mass (for q = p (1 + e) it is int p e^2 / 2), which is what
polygon irradiance errors see, and it needs only samples of p:
    T = 2 - 4 E_p[ q / (p + q) ]
because q integrates to 1 over the sphere (its mass below the horizon counts as error). The
expectation has a bounded integrand and uses fixed stratified VNDF samples weighted by G2/G1,
so every cell is fitted at once with Adam, on CPU or CUDA.

Table: Minv = [[a, 0, b], [0, 1, 0], [c, 0, d]] (view in the xz-plane, +x towards the view),
stored as (a, b, c, d); magnitude = int lobe, fresnel = int lobe (1 - cos_d)^5, so that
specular = F0 magnitude + (1 - F0) fresnel.
"""

import numpy as np
import torch

from . import grid
from .ltc_torch import COS_MEDIAN_SLOPE, triangular_discrimination
from .progress import tqdm
from .targets import magnitude_fresnel, stratified_lobe


def _minv(theta: torch.Tensor, minv0: torch.Tensor) -> torch.Tensor:
    """Minv = A(theta) Minv0 with A acting in cosine space, where the lobe has unit width:
    theta shifts and tilts in units of that width (one Adam step size suits every cell), and
    the exponentials keep the scales positive."""
    a = torch.zeros_like(minv0)
    a[:, 0, 0], a[:, 0, 2] = torch.exp(theta[:, 0]), theta[:, 1]
    a[:, 1, 1] = 1.0
    a[:, 2, 0], a[:, 2, 2] = theta[:, 2], torch.exp(theta[:, 3])
    return a @ minv0


def _init(dirs: torch.Tensor, weight: torch.Tensor) -> torch.Tensor:
    """Minv0 of a cosine turned to the lobe's mean direction in the xz-plane and scaled to the
    lobe's median slopes across it (in-plane and along y), normalised so that m11 = 1."""
    wn = weight / weight.sum(1, keepdim=True)
    mean = (wn[..., None] * dirs).sum(1)
    beta = torch.atan2(mean[:, 0], mean[:, 2])
    t1 = torch.stack([torch.cos(beta), torch.zeros_like(beta), -torch.sin(beta)], -1)
    nz = torch.stack([torch.sin(beta), torch.zeros_like(beta), torch.cos(beta)], -1)
    z = (dirs * nz[:, None]).sum(-1).clamp(min=1e-6)
    valid = (weight > 0) & ((dirs * nz[:, None]).sum(-1) > 0)
    slope1 = torch.where(valid, ((dirs * t1[:, None]).sum(-1) / z).abs(), torch.nan)
    slope2 = torch.where(valid, (dirs[..., 1] / z).abs(), torch.nan)
    s1 = slope1.nanmedian(1).values / COS_MEDIAN_SLOPE
    s2 = slope2.nanmedian(1).values / COS_MEDIAN_SLOPE
    m = torch.zeros(len(beta), 3, 3, dtype=dirs.dtype, device=dirs.device)
    m[:, :, 0] = s1.clamp(1e-4, 1.0)[:, None] * t1
    m[:, 1, 1] = s2.clamp(1e-4, 1.0)
    m[:, :, 2] = nz
    minv0 = torch.linalg.inv(m)
    return minv0 / minv0[:, 1, 1, None, None]


def _density(minv: torch.Tensor, w: torch.Tensor) -> torch.Tensor:
    """ltc_density for this table's sparse Minv, written out (several times faster)."""
    a, b = minv[:, 0, 0, None], minv[:, 0, 2, None]
    c, d = minv[:, 2, 0, None], minv[:, 2, 2, None]
    x, y, z = w[..., 0], w[..., 1], w[..., 2]
    vx, vz = a * x + b * z, c * x + d * z
    l2 = vx * vx + y * y + vz * vz
    return vz.clamp(min=0.0) * (a * d - b * c).abs() / (torch.pi * l2 * l2)


def _objective(minv, dirs, weight, p):
    return triangular_discrimination(_density(minv, dirs), weight, p)


def fit_cells(wo: np.ndarray, alpha: np.ndarray, side: int = 32, iters: int = 300,
              lr: float = 0.03, seed: int = 1, device: str = "cpu", progress: bool = True):
    """Fit the LTCs of the given cells (flattened); returns (Minv (B, 3, 3) float64 numpy,
    final objective (B,)). Cells with cos_theta_v = 1 are kept rotationally symmetric."""
    wo, alpha = wo.reshape(-1, 3), alpha.reshape(-1)
    t = stratified_lobe(wo, alpha, alpha, side, seed, device)
    # float32 is accurate enough for these bounded ratios and ~4x faster on CPU than float64.
    dirs, weight = t["dirs"], t["weight"]
    p = t["value"] / weight.mean(1, keepdim=True)
    minv0 = _init(dirs.double(), weight.double()).float()
    # Normal incidence: the lobe is rotationally symmetric, so Minv = diag(1, 1, d) exactly
    # (lookups rotate it about z, so any other a would make them discontinuous there).
    normal = torch.as_tensor(wo[:, 2] >= 1.0, device=dirs.device)
    minv0[normal, 0, 0] = 1.0
    minv0[normal, 0, 2] = minv0[normal, 2, 0] = 0.0
    mask = torch.ones(len(alpha), 4, device=dirs.device)
    mask[normal, :3] = 0.0
    theta = torch.zeros_like(mask, requires_grad=True)
    opt = torch.optim.Adam([theta], lr=lr)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, iters)
    for _ in tqdm(range(iters), desc="iso fit", disable=not progress, mininterval=2.0):
        opt.zero_grad()
        loss = _objective(_minv(theta * mask, minv0), dirs, weight, p)
        loss.sum().backward()
        opt.step()
        sched.step()
    with torch.no_grad():
        minv = _minv(theta * mask, minv0)
        loss = _objective(minv, dirs, weight, p)
        # Degenerate cells (grazing and alpha ~ 0: a delta on the horizon) can blow up in float32;
        # keep the initial guess wherever the fit did not improve on it.
        loss0 = _objective(minv0, dirs, weight, p)
        worse = ~(loss <= loss0) | ~torch.isfinite(minv).all(-1).all(-1)
        minv[worse], loss[worse] = minv0[worse], loss0[worse]
    return minv.double().cpu().numpy(), loss.cpu().numpy()


def fit_table(n: int = grid.ISO_N, side: int = 32, iters: int = 300, seed: int = 1,
              device: str = "cpu", mag_side: int = 128, progress: bool = True) -> dict:
    """The whole table as the arrays stored in warp_ltc/data/ltc_iso.npz."""
    wo, alpha = grid.iso_grid(n)
    minv, loss = fit_cells(wo, alpha, side, iters, seed=seed, device=device, progress=progress)
    mag, fres = magnitude_fresnel(wo, alpha, alpha, mag_side, seed + 1, device)
    coeffs = minv[:, [0, 0, 2, 2], [0, 2, 0, 2]].reshape(n, n, 4)
    return {"minv": coeffs.astype(np.float32), "magnitude": mag.astype(np.float32),
            "fresnel": fres.astype(np.float32), "objective": loss.reshape(n, n).astype(np.float32),
            "settings": dict(samples_per_cell=side * side, iters=iters, seed=seed,
                             magnitude_samples=mag_side * mag_side, objective="triangular")}
