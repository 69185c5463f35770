"""Anisotropic GGX LTC table, 8^4 over (roughness_x, lambda, theta_v, phi_v) (see grid.py).

Fit (KT et al. 2022): per cell, the sliced-Wasserstein distance between samples of the LTC,
normalize(M c) for fixed stratified cosine samples c, and exact samples of the GGX lobe
(VNDF proposals accepted with probability G2/G1). All cells are fitted at once with Adam on
M = M0 (I + Delta), M0 from the lobe's mean and spread, so that Delta is in cosine-space units.

Then Minv = M^-1 is aligned (ltc_torch.align), and the symmetries are imposed exactly rather
than hoped for: phi_v = 0 cells commute with the y mirror, phi_v = pi/2 cells with the x mirror,
theta_v = 0 cells are diagonal and phi-independent, and lambda = 1 (isotropic) cells are the
phi_v = 0 cell turned about z, R(phi) Minv R(-phi). Lookups fold onto these planes, so this is
what makes them continuous. Magnitude and Fresnel are 4D tables as in isotropic.py.
"""

import math

import numpy as np
import torch
from tqdm import tqdm

from . import grid
from .ltc_torch import align, cosine_samples, ltc_density, moment_init, triangular_discrimination
from .targets import accepted_lobe, magnitude_fresnel, stratified_lobe


def sliced_wasserstein(x: torch.Tensor, y_sorted_fn, d: torch.Tensor) -> torch.Tensor:
    """Per-cell mean squared 1D Wasserstein-2 over directions d (K, 3)."""
    xs = torch.sort(x @ d.T, dim=1).values
    return ((xs - y_sorted_fn(d)) ** 2).mean(dim=(1, 2))


def fit_cells(wo, ax, ay, samples=512, iters=400, lr=0.01, n_dirs=8, seed=1, device="cpu",
              progress=True):
    """Fit M for flattened cells; returns (Minv (B, 3, 3) float64 numpy, final SW (B,))."""
    gen = torch.Generator().manual_seed(seed)
    side = math.isqrt(samples)
    samples = side * side  # stratified cosine samples: a square count, matched by the targets
    y = accepted_lobe(wo.reshape(-1, 3), ax.reshape(-1), ay.reshape(-1), samples, seed, device)
    c = cosine_samples(side, gen, torch.float32).to(y.device)
    y_sorted = lambda d: torch.sort(y @ d.T, dim=1).values  # noqa: E731
    m0 = moment_init(y.double()).float()
    delta = torch.zeros_like(m0, requires_grad=True)
    eye = torch.eye(3, device=y.device)
    opt = torch.optim.Adam([delta], lr=lr)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, iters)
    for _ in tqdm(range(iters), desc="aniso fit", disable=not progress, mininterval=2.0):
        d = torch.nn.functional.normalize(torch.randn(n_dirs, 3, generator=gen), dim=-1).to(y.device)
        x = torch.nn.functional.normalize(torch.einsum("bij,nj->bni", m0 @ (eye + delta), c), dim=-1)
        opt.zero_grad()
        sliced_wasserstein(x, y_sorted, d).sum().backward()
        opt.step()
        sched.step()
    with torch.no_grad():
        m = m0 @ (eye + delta)
        bad = ~torch.isfinite(m).all(-1).all(-1) | ~(torch.linalg.det(m).abs() > 1e-12)
        m[bad] = m0[bad]  # degenerate cells (a delta on the horizon): keep the initial guess
        d = torch.nn.functional.normalize(torch.randn(64, 3, generator=gen), dim=-1).to(y.device)
        x = torch.nn.functional.normalize(torch.einsum("bij,nj->bni", m, c), dim=-1)
        loss = sliced_wasserstein(x, y_sorted, d)
    return torch.linalg.inv(m.double()).cpu().numpy(), loss.cpu().numpy()


def polish(wo, ax, ay, minv0: np.ndarray, side=32, iters=200, lr=0.02, seed=1, device="cpu",
           progress=True):
    """Refine the SW fits by the triangular discrimination of isotropic.py (a general 3x3
    Minv = A Minv0, A acting in cosine space). SW measures distances along random 3D
    directions, so it barely sees the narrow axis of a strongly anisotropic lobe; started from
    the SW fit this polish fixes that. Returns (Minv, objective before, objective after)."""
    t = stratified_lobe(wo.reshape(-1, 3), ax.reshape(-1), ay.reshape(-1), side, seed, device)
    dirs, weight = t["dirs"], t["weight"]
    p = t["value"] / weight.mean(1, keepdim=True)
    m0 = torch.from_numpy(minv0).float().to(dirs.device)
    m0 = m0 / torch.linalg.matrix_norm(m0)[:, None, None]
    theta = torch.zeros_like(m0, requires_grad=True)
    eye = torch.eye(3, device=dirs.device)

    def minv_of(th):
        return (torch.diag_embed(torch.exp(torch.diagonal(th, dim1=1, dim2=2))) + th * (1 - eye)) @ m0

    def objective(th):
        return triangular_discrimination(ltc_density(minv_of(th), dirs), weight, p)

    opt = torch.optim.Adam([theta], lr=lr)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, iters)
    with torch.no_grad():
        before = objective(theta)
    for _ in tqdm(range(iters), desc="aniso polish", disable=not progress, mininterval=2.0):
        opt.zero_grad()
        objective(theta).sum().backward()
        opt.step()
        sched.step()
    with torch.no_grad():
        after = objective(theta)
        keep = after < before  # never worse than the SW fit
        out = torch.where(keep[:, None, None], minv_of(theta), m0)
        after = torch.minimum(after, before)
    return out.double().cpu().numpy(), before.cpu().numpy(), after.cpu().numpy()


def _rot_z(phi: np.ndarray) -> np.ndarray:
    c, s = np.cos(phi), np.sin(phi)
    r = np.zeros(np.shape(phi) + (3, 3))
    r[..., 0, 0], r[..., 0, 1], r[..., 1, 0], r[..., 1, 1], r[..., 2, 2] = c, -s, s, c, 1.0
    return r


def impose_symmetries(minv: np.ndarray) -> np.ndarray:
    """minv (n, n, n, n, 3, 3) aligned -> the same with the exact symmetries (module doc)."""
    n = minv.shape[0]
    out = minv.copy()
    out[:, :, :, 0][..., [0, 1, 1, 2], [1, 0, 2, 1]] = 0.0  # phi = 0: y mirror
    out[:, :, :, -1][..., [0, 1, 0, 2], [1, 0, 2, 0]] = 0.0  # phi = pi/2: x mirror
    diag = np.diagonal(out[:, :, 0, 0], axis1=-2, axis2=-1).copy()
    diag[:, -1, :2] = diag[:, -1, :2].mean(-1, keepdims=True)  # isotropic: round
    out[:, :, 0] = (np.eye(3) * diag[..., None, :])[:, :, None]  # theta = 0: no phi dependence
    phi = np.arange(n) / (n - 1) * (np.pi / 2)
    r = _rot_z(phi)
    out[:, -1] = r @ out[:, -1, :, :1] @ np.swapaxes(r, -1, -2)  # isotropic: turned phi = 0
    return out / np.linalg.norm(out, axis=(-2, -1), keepdims=True)


def fit_table(samples: int = 576, iters: int = 400, seed: int = 1, device: str = "cpu",
              n: int = grid.ANISO_N, mag_side: int = 128, polish_iters: int = 300,
              progress: bool = True) -> dict:
    """The table as stored in ltc_aniso.npz; 'objective' is the triangular discrimination
    after polishing (0 for derived cells)."""
    wo, ax, ay = grid.aniso_grid(n)
    # Cells that impose_symmetries derives from others are not fitted.
    fit = np.ones((n,) * 4, bool)
    fit[:, :, 0, 1:] = False
    fit[:, -1, :, 1:] = False
    minv = np.tile(np.eye(3), (n,) * 4 + (1, 1))
    loss = np.zeros((n,) * 4)
    m, sw = fit_cells(wo[fit], ax[fit], ay[fit], samples, iters, seed=seed, device=device,
                      progress=progress)
    m, t_sw, t_polished = polish(wo[fit], ax[fit], ay[fit], m, iters=polish_iters, seed=seed + 2,
                                 device=device, progress=progress)
    minv[fit] = align(torch.from_numpy(m)).numpy()
    loss[fit] = t_polished
    minv = impose_symmetries(minv)
    mag, fres = magnitude_fresnel(wo, ax, ay, mag_side, seed + 1, device)
    return {"minv": minv.astype(np.float32), "magnitude": mag.astype(np.float32),
            "fresnel": fres.astype(np.float32), "objective": loss.astype(np.float32),
            "settings": dict(samples_per_cell=math.isqrt(samples) ** 2, iters=iters, seed=seed,
                             directions_per_iter=8, objective="sliced-W2, then triangular polish",
                             polish_iters=polish_iters, polish_samples=1024,
                             triangular_before_polish_median=float(np.median(t_sw)),
                             triangular_after_polish_median=float(np.median(t_polished)),
                             magnitude_samples=mag_side * mag_side)}
