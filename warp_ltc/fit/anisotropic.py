"""Anisotropic GGX LTC table, 8^4 over (alpha_x, alpha_y / alpha_x, theta_v, phi_v) (grid.py;
since v1.5 both alpha axes linear, as KT 2022's).

Fit (KT et al. 2022): per cell, the sliced-Wasserstein distance between samples of the LTC,
normalize(M c) for stratified cosine samples c, and exact samples of the GGX lobe (VNDF
proposals accepted with probability G2/G1). All cells are fitted at once with Adam on
M = M0 (I + Delta), M0 from the lobe's mean and spread, so that Delta is in cosine-space units.

Stage 1 (per node, `stage1_cells`): the SW fit, then Minv = M^-1 aligned (ltc_torch.align)
with the symmetries imposed (impose_symmetries). v1.5: W1 (KT's L1 of sorted projections) on
fresh lobe and cosine samples every step (a fixed set of 576 is overfitted), 1024 samples,
64 directions, 6000 steps (3.5 min on an H100); the triangular-discrimination `polish` of
v1.4 is off (polish_iters=0: it hurts fresh-sample fits). The lambda = 1 nodes are not fitted:
`iso_slice` takes them from our iso table, so the isotropic limit is that table's lobe. Nor are
the alpha_x = ALPHA_MIN nodes (i = 0), where alpha_y clamps to alpha_x whatever lambda: they
are copies of their lambda = 1 node (`alpha_row_from_slice`, v1.7), held in stage 2 as well.

Stage 2 (the whole table, refine.py): all nodes refitted jointly through the quadrilinear
lookup, on the polygon irradiance error of random training lights.
Magnitude and Fresnel are 4D tables as in isotropic.py.
"""

import math
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from . import grid
from .ltc_torch import align, cosine_samples, ltc_density, moment_init, triangular_discrimination
from .polygons import LOW_ALPHA_EXTRA_LOG2
from .progress import tqdm
from .refine import (HOLD_ALPHA_MIN, IRRADIANCE_LOSS, IRRADIANCE_WEIGHT, LOBE_WEIGHT, REFINE_ITERS, REFINE_LR, TAIL_WEIGHT,
                     THIN_NODES, THIN_RATIO, canonical_forward, refine_table)
from .targets import accepted_lobe, magnitude_fresnel, stratified_lobe
from .training_lights import (POLYGON_SAMPLES_LOG2, POLYGON_SEED_OFFSET, POLYGONS_PER_POINT,
                              finish_training_lights, start_training_lights)


POLISH_SW_TOLERANCE = 1.5  # a polish may raise the SW distance by at most this factor (stage1_cells)
POLISH_GUARD_RATIO = 0.25  # ... where alpha_y / alpha_x is below this


def sliced_wasserstein(x: torch.Tensor, y: torch.Tensor, d: torch.Tensor, power: int = 2) -> torch.Tensor:
    """Per-cell sliced Wasserstein distance between sample sets x and y (B, N, 3) over
    directions d (K, 3): the mean of |sorted projections' difference|^power, so 2 gives the
    squared W2 and 1 the W1 (KT 2022's public fit uses the L1 of the sorted projections)."""
    diff = torch.sort(x @ d.T, dim=1).values - torch.sort(y @ d.T, dim=1).values
    return (diff * diff if power == 2 else diff.abs()).mean(dim=(1, 2))


def ltc_samples(m: torch.Tensor, c: torch.Tensor) -> torch.Tensor:
    """Samples of the LTC with forward matrices m (B, 3, 3): normalize(M c) for cosine samples c."""
    return torch.nn.functional.normalize(torch.einsum("bij,nj->bni", m, c), dim=-1)


def fit_cells(wo, ax, ay, samples=512, iters=400, lr=0.01, n_dirs=8, seed=1, device="cpu",
              progress=True, fresh=False, sw_power=2):
    """Fit M for flattened cells; returns (Minv (B, 3, 3) float64 numpy, final SW (B,)).
    fresh: new lobe and cosine samples every iteration (else one fixed set, which a fit of 576
    samples overfits: per-node polygon error 5.3 -> 4.3 % at roughness 6/7, RESULTS.md).
    sw_power: the fit's loss, 2 (squared W2) or 1 (W1); the returned SW is W2 either way."""
    if sw_power not in (1, 2):
        raise ValueError(f"fit_cells: sw_power must be 1 or 2, got {sw_power!r}")
    gen = torch.Generator().manual_seed(seed)
    side = math.isqrt(samples)
    samples = side * side  # stratified cosine samples: a square count, matched by the targets
    y = accepted_lobe(wo.reshape(-1, 3), ax.reshape(-1), ay.reshape(-1), samples, seed, device)
    c = cosine_samples(side, gen, torch.float32).to(y.device)
    m0 = moment_init(y.double()).float()
    delta = torch.zeros_like(m0, requires_grad=True)
    eye = torch.eye(3, device=y.device)
    opt = torch.optim.Adam([delta], lr=lr)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, iters)
    for it in tqdm(range(iters), desc="aniso fit", disable=not progress, mininterval=2.0):
        if fresh:
            y = accepted_lobe(wo.reshape(-1, 3), ax.reshape(-1), ay.reshape(-1), samples, seed + 1 + it, device)
            c = cosine_samples(side, gen, torch.float32).to(y.device)
        d = torch.nn.functional.normalize(torch.randn(n_dirs, 3, generator=gen), dim=-1).to(y.device)
        x = ltc_samples(m0 @ (eye + delta), c)
        opt.zero_grad()
        sliced_wasserstein(x, y, d, sw_power).sum().backward()
        opt.step()
        sched.step()
    with torch.no_grad():
        m = m0 @ (eye + delta)
        bad = ~torch.isfinite(m).all(-1).all(-1) | ~(torch.linalg.det(m).abs() > 1e-12)
        m[bad] = m0[bad]  # degenerate cells (a delta on the horizon): keep the initial guess
        d = torch.nn.functional.normalize(torch.randn(64, 3, generator=gen), dim=-1).to(y.device)
        loss = sliced_wasserstein(ltc_samples(m, c), y, d)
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


def sw_distance(minv: np.ndarray, wo, ax, ay, samples=1024, n_dirs=64, seed=7, device="cpu") -> np.ndarray:
    """Per-cell sliced-W2 of the LTC (local Minv) against fresh exact lobe samples, over n_dirs
    fixed random directions: the check that a polished fit did not move the lobe's mass."""
    gen = torch.Generator().manual_seed(seed)
    side = math.isqrt(samples)
    y = accepted_lobe(wo.reshape(-1, 3), ax.reshape(-1), ay.reshape(-1), side * side, seed, device)
    c = cosine_samples(side, gen, torch.float32).to(y.device)
    d = torch.nn.functional.normalize(torch.randn(n_dirs, 3, generator=gen), dim=-1).to(y.device)
    m = torch.linalg.inv(torch.from_numpy(minv).double()).float().to(y.device)
    return sliced_wasserstein(ltc_samples(m, c), y, d).cpu().numpy()


def stage1_cells(wo, ax, ay, samples=576, iters=400, polish_side=32, polish_iters=300, seed=1,
                 device="cpu", progress=True, fresh=False, n_dirs=8, sw_power=2):
    """Stage 1 for flattened cells: the SW fit, then the polish where it keeps the lobe's mass
    in place. For very thin lobes (alpha_y / alpha_x < 0.05) the polish's 1024 stratified
    samples misjudge the lobe: it lowers their estimated discrimination while moving the LTC
    off the lobe (SW x5, polygon-irradiance median error 8 % -> 17 % at lambda = 1/7), so
    where alpha_y / alpha_x < POLISH_GUARD_RATIO a polish that raises the SW distance above
    POLISH_SW_TOLERANCE x the SW fit's is dropped. Wider lobes are always polished: there the
    discrimination is well estimated (it is the iso table's objective) and SW the cruder fit.
    Returns (Minv (B, 3, 3), discrimination objective (B,), polished (B,) bool)."""
    m_sw, _ = fit_cells(wo, ax, ay, samples, iters, n_dirs=n_dirs, seed=seed, device=device, progress=progress,
                        fresh=fresh, sw_power=sw_power)
    m_pol, t_sw, t_pol = polish(wo, ax, ay, m_sw, side=polish_side, iters=polish_iters, seed=seed + 2,
                                device=device, progress=progress)
    sw = sw_distance(np.stack([m_sw, m_pol]).reshape(-1, 3, 3), np.concatenate([wo, wo]),
                     np.concatenate([ax, ax]), np.concatenate([ay, ay]), seed=seed + 3, device=device)
    keep = (sw[len(wo):] <= POLISH_SW_TOLERANCE * sw[:len(wo)]) | (ay / ax >= POLISH_GUARD_RATIO)
    return np.where(keep[:, None, None], m_pol, m_sw), np.where(keep, t_pol, t_sw), keep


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
    r = grid.rot_z(phi)
    out[:, -1] = r @ out[:, -1, :, :1] @ np.swapaxes(r, -1, -2)  # isotropic: turned phi = 0
    return out / np.linalg.norm(out, axis=(-2, -1), keepdims=True)


def iso_slice(n: int = grid.ANISO_N, device: str = "cpu") -> np.ndarray:
    """The lambda = 1 nodes (n, n, n, 3, 3) over (alpha_x, theta_v, phi_v) as local Minv of unit
    norm, from our isotropic table (warp_ltc/data/ltc_iso.npz through its lookup), turned to
    each phi_v: the aniso table's isotropic limit is then the iso table's lobe by construction."""
    from .. import tables

    i, k = [a.ravel() for a in np.meshgrid(np.arange(n), np.arange(n), indexing="ij")]
    alpha = grid.aniso_alphas(i / (n - 1), 1.0)[0]
    wo = grid.view_dir(grid.cos_from_t(k / (n - 1)), 0.0)
    device = device if str(device).startswith("cuda") else "cpu"  # Warp's CPU or CUDA lookup
    m = tables.lookup_iso(tables.load_iso_table(device), wo, alpha, device)[0].astype(np.float64)
    m = (m / np.linalg.norm(m, axis=(-2, -1), keepdims=True)).reshape(n, n, 1, 3, 3)
    r = grid.rot_z(np.arange(n) / (n - 1) * (np.pi / 2))
    return r @ m @ np.swapaxes(r, -1, -2)


def alpha_row_from_slice(minv: np.ndarray) -> np.ndarray:
    """minv (n, n, n, n, 3, 3) with its alpha_x = ALPHA_MIN row (i = 0) set to that row's
    lambda = 1 node: there alpha_y = max(alpha_x lambda, ALPHA_MIN) = alpha_x for every lambda,
    so the lobe is the isotropic one. Fitted on their own (v1.6), those near-mirror lobes came
    out with up to half their mass below the horizon at grazing views (tests/test_ltc_ratio::test_03)."""
    out = minv.copy()
    out[0] = minv[0, -1:]
    return out


def fit_table(samples: int = 576, iters: int = 400, seed: int = 1, device: str = "cpu",
              n: int = grid.ANISO_N, mag_side: int = 128, polish_iters: int = 0,
              refine_iters: int = REFINE_ITERS, refine_points: int = 16000, stage1=None,
              progress: bool = True, fresh: bool = True, n_dirs: int = 8, stage1_only: bool = False,
              sw_power: int = 1, blend: str = "local", from_iso: bool = True,
              refine_lr: float | None = None, refine_loss: str | None = None,
              refine_tail_weight: float | None = None, targets_cache=None,
              lights_beside: bool | None = None) -> dict:
    """The table as stored in ltc_aniso.npz: 'm' (forward M after stage 2, in the view frame, or
    the local one for blend "local"), 'stage1_minv'
    (the per-node fits, local aligned Minv), magnitude, fresnel, and 'objective' (stage 1's
    triangular discrimination after polishing; 0 for derived cells). `stage1` (an earlier
    file's stage1_minv) skips stage 1; `stage1_only` stops after it (stage1_minv, objective:
    what `stage1` takes, so that stage 1 can run on a GPU and stage 2 elsewhere). `lights_beside`
    (default: on CUDA) computes stage 2's training lights in a child process during stage 1."""
    wo, ax, ay = grid.aniso_grid(n)
    start = time.perf_counter()
    beside, tmp = None, None
    if lights_beside is None:
        lights_beside = str(device).startswith("cuda")
    if lights_beside and stage1 is None and not stage1_only and not (targets_cache and Path(targets_cache).exists()):
        if targets_cache is None:
            tmp = tempfile.TemporaryDirectory(prefix="ltc_lights_")
            targets_cache = Path(tmp.name) / "lights.npz"
        beside = start_training_lights(Path(targets_cache), refine_points, seed + 10, n, device)
    objective = f"sliced-W{sw_power}" + (", then triangular polish" if polish_iters else "")
    settings = dict(seed=seed, isotropic_slice="iso table (ltc_iso.npz)" if from_iso else "fitted")
    if stage1 is None:  # else the file's own metadata tells (the CLI keeps it as meta["stage1_run"])
        settings.update(samples_per_cell=math.isqrt(samples) ** 2, iters=iters, directions_per_iter=n_dirs,
                        fresh_samples=fresh, objective=objective, polish_iters=polish_iters, polish_samples=1024)
    loss = np.zeros((n,) * 4)
    if stage1 is None:
        # Cells that impose_symmetries derives from others are not fitted.
        fit = np.ones((n,) * 4, bool)
        fit[:, :, 0, 1:] = False
        fit[:, -1, :, 1:] = False
        fit[:, -1] &= not from_iso  # the lambda = 1 slice comes from the iso table
        fit[0, :-1] = False  # alpha_x = ALPHA_MIN: copies of its lambda = 1 node (alpha_row_from_slice)
        minv = np.tile(np.eye(3), (n,) * 4 + (1, 1))
        m, t, polished = stage1_cells(wo[fit], ax[fit], ay[fit], samples, iters, polish_iters=polish_iters,
                                      seed=seed, device=device, progress=progress, fresh=fresh, n_dirs=n_dirs,
                                      sw_power=sw_power)
        minv[fit] = align(torch.from_numpy(m)).numpy()
        loss[fit] = t
        minv = impose_symmetries(minv)
        settings.update(triangular_median=float(np.median(t)), polished_fraction=float(polished.mean()) if polish_iters else 0.0,
                        polish_sw_tolerance=POLISH_SW_TOLERANCE, polish_guard_ratio=POLISH_GUARD_RATIO)
    else:
        minv, loss = stage1
        settings["stage1"] = "taken from an earlier fit's stage1_minv (same stage-1 code)"
    if from_iso:
        minv[:, -1] = iso_slice(n, device)
    minv = impose_symmetries(alpha_row_from_slice(minv))  # (rounds the slice's theta_v = 0 node)
    if stage1 is None:
        settings["stage1_seconds"] = round(time.perf_counter() - start, 1)
    if beside is not None:  # the wait: how much longer the lights took than stage 1
        settings["training_lights_seconds"] = finish_training_lights(beside, Path(targets_cache))
        settings["training_lights"] = "child process beside stage 1"
        settings["training_lights_wait_seconds"] = round(time.perf_counter() - start - settings["stage1_seconds"], 1)
    if stage1_only:
        return {"stage1_minv": minv.astype(np.float32), "objective": loss.astype(np.float32), "settings": settings}
    view, before, after = refine_table(canonical_forward(minv.astype(np.float64)), refine_points,
                                       iters=refine_iters, seed=seed + 10, device=device,
                                       progress=progress, blend=blend, lr=refine_lr or REFINE_LR,
                                       loss=refine_loss, tail_weight=refine_tail_weight,
                                       targets_cache=targets_cache)
    if tmp is not None:
        tmp.cleanup()
    settings.update(stage2="joint refit through the quadrilinear lookup", blend=blend, refine_iters=refine_iters,
                    refine_points=refine_points + n ** 4, refine_samples=16 * 16, refine_lr=refine_lr or REFINE_LR,
                    refine_lobe_weight=LOBE_WEIGHT, refine_irradiance_weight=IRRADIANCE_WEIGHT,
                    refine_irradiance_loss=refine_loss or IRRADIANCE_LOSS,
                    refine_tail_weight=TAIL_WEIGHT if refine_tail_weight is None else refine_tail_weight,
                    refine_polygons_per_point=POLYGONS_PER_POINT,
                    refine_polygon_samples=2 << POLYGON_SAMPLES_LOG2,
                    refine_polygon_extra_log2_below_alpha=[list(b) for b in LOW_ALPHA_EXTRA_LOG2],
                    refine_polygon_seed=seed + 10 + POLYGON_SEED_OFFSET,
                    stage2_thin_ratio=THIN_RATIO, stage2_thin_nodes=THIN_NODES, stage2_hold_alpha_min=HOLD_ALPHA_MIN,
                    refine_objective_before=before, refine_objective_after=after)
    mag, fres = magnitude_fresnel(wo, ax, ay, mag_side, seed + 1, device)
    settings["magnitude_samples"] = mag_side * mag_side
    return {"m": view.astype(np.float32), "stage1_minv": minv.astype(np.float32),
            "magnitude": mag.astype(np.float32), "fresnel": fres.astype(np.float32),
            "objective": loss.astype(np.float32), "settings": settings}


# ---- stage 2 ---------------------------------------------------------------------------------
