"""Stage 2 of the anisotropic fit (anisotropic.py runs stage 1 and calls this).

Stage 2 (the whole table, `refine_table`): what ships is what the lookup interpolates, so the
node values are optimised jointly *through the quadrilinear lookup*, M = M0 (I + Delta) per
node, at the nodes and at random points, with the symmetries built into the parameterisation
(`table_symmetries`, on the view-frame form M_view = R(-phi_v) M R(phi_v) of `canonical_forward`:
phi_v = 0 and pi/2 nodes mirror-symmetric, lambda = 1 nodes phi-independent, theta_v = 0 nodes
diagonal). The table stores M and the lookup blends it either as stored, in the local frame
(blend "local", KT's lookup, v1.5) or in the view frame (blend "view", v1.2-1.4, which on
v1.4's stage 1 took the random-point lobe L1 from 0.32 to 0.24 but on v1.5's loses the median
irradiance error, RESULTS.md). The objective is mainly what users see, the polygon irradiance
error: 64 random triangles/quads per point drawn like the benchmark's lights with other seeds
(polygons.py; the benchmark's stay held out), their float64 lobe integrals precomputed (with
2^2-2^4 x the MIS samples for narrow lobes, whose noisy targets misled the fit), and the exact
LTC integral written differentiably (polygon_torch.py). Per polygon (`IRRADIANCE_LOSS`, v1.5)
the error is a soft count of lights above 5.5 % relative error, which lowers the median, plus
sqrt|log(E_ltc / E)| + max(log(E_ltc / E), 0) for the tails. The triangular discrimination
stays in with weight 0.3 (`LOBE_WEIGHT`) as a regulariser between the polygons, without the
thinnest lobes (alpha_y / alpha_x < THIN_RATIO, misjudged by 256 samples). 100 Adam steps at
lr 2e-3 (v1.4: 400 at 1e-2; on v1.5's stage 1, lr 1e-2 or the sqrt/log loss alone lowered
p90/p99 further but raised the median above KT's).
The lambda = 1 slice is held (HOLD_ISOTROPIC): refitted, its grazing nodes left the isotropic
lobe. So is the alpha_x = ALPHA_MIN row (HOLD_ALPHA_MIN, v1.7), a copy of that slice's node.
"""

import numpy as np
import torch

from . import grid
from .ltc_torch import ltc_density, triangular_discrimination
from .polygon_torch import irradiance_error, ltc_polygon
from .progress import tqdm
from .targets import stratified_lobe
from .training_lights import refinement_points, training_lights

THIN_RATIO = 0.05  # stage 2 leaves out points with alpha_y / alpha_x below this ...
THIN_NODES = 0  # ... and holds the lambda nodes j < THIN_NODES at stage 1 (v1.3: 2; v1.4: none)
HOLD_ISOTROPIC = True  # stage 2 holds the lambda = 1 nodes at stage 1 ...
HOLD_ALPHA_MIN = True  # ... and the alpha_x = ALPHA_MIN nodes (i = 0), the isotropic lobe whatever lambda (v1.7)
LOBE_WEIGHT = 0.3  # stage 2: weight of the triangular-discrimination lobe term ...
IRRADIANCE_WEIGHT = 1.0  # ... and of the polygon-irradiance term (0: none, as up to v1.3)
IRRADIANCE_LOSS = "count_sqrt_over"  # polygon_torch.irradiance_error kind (v1.4: "sqrt_over")
TAIL_WEIGHT = 2.0  # ... and the weight of its sqrt_over part (v1.6; v1.5: 1)
SHARE_POWER = 0.0  # per-polygon weight (1 - SHARE_MIX) + SHARE_MIX share^SHARE_POWER / mean
SHARE_MIX = 1.0
REFINE_LR = 2e-3  # v1.4: 1e-2, whose first steps already cost the median (RESULTS.md)
REFINE_ITERS = 100  # v1.4: 400


def _minimal_frame(d: np.ndarray) -> np.ndarray:
    """(..., 3) unit d (d_z > -1) -> (..., 3, 2): the x and y axes turned by the minimal
    rotation taking z to d."""
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    k = 1.0 / (1.0 + z)
    e1 = np.stack([1 - k * x * x, -k * x * y, -x], -1)
    e2 = np.stack([-k * x * y, 1 - k * y * y, -y], -1)
    return np.stack([e1, e2], -1)


def canonical_forward(minv: np.ndarray) -> np.ndarray:
    """Local Minv (n, n, n, n, 3, 3), det > 0 -> canonical view-frame forward M (module doc)."""
    m = np.linalg.inv(minv)
    m = m / np.linalg.norm(m[..., :, 2], axis=-1)[..., None, None]
    b = np.swapaxes(_minimal_frame(m[..., :, 2]), -1, -2) @ m[..., :, :2]
    u, _, vh = np.linalg.svd(b)  # b (vh^T u^T) = u s u^T: symmetric, positive as det M > 0
    m[..., :, :2] = m[..., :, :2] @ np.swapaxes(vh, -1, -2) @ np.swapaxes(u, -1, -2)
    n = m.shape[0]
    r = grid.rot_z(np.arange(n) / (n - 1) * (np.pi / 2))
    view = np.swapaxes(r, -1, -2) @ m @ r
    view[:, :, 0] = m[:, :, 0]  # theta_v = 0: local frame
    return view


def table_symmetries(p: torch.Tensor) -> torch.Tensor:
    """(n, n, n, n, 3, 3) view-frame M -> the same with the symmetries of the module doc."""
    n = p.shape[0]
    t = p.clone()
    for l in (0, n - 1):
        for a, b in ((0, 1), (1, 0), (1, 2), (2, 1)):
            t[:, :, :, l, a, b] = 0.0
    t[:, -1] = t[:, -1, :, :1].expand_as(t[:, -1]).clone()
    d = torch.diagonal(t[:, :, 0, 0], dim1=-2, dim2=-1).clone()
    d[:, -1, :2] = d[:, -1, :2].mean(-1, keepdim=True)
    t[:, :, 0] = torch.diag_embed(d)[:, :, None].expand(-1, -1, n, -1, -1)
    return t


def _rot_t(phi: torch.Tensor) -> torch.Tensor:
    c, s = torch.cos(phi), torch.sin(phi)
    z, o = torch.zeros_like(c), torch.ones_like(c)
    return torch.stack([c, -s, z, s, c, z, z, z, o], -1).reshape(-1, 3, 3)


def view_to_local(view: torch.Tensor) -> torch.Tensor:
    """View-frame table (n, n, n, n, 3, 3) -> the local-frame one a "local" blend stores:
    R(phi_v) M_view R(-phi_v), the theta_v = 0 row (already local) as it is."""
    n = view.shape[0]
    r = torch.from_numpy(grid.rot_z(np.arange(n) / (n - 1) * (np.pi / 2))).to(view)
    return torch.cat([view[:, :, :1], (r @ view @ r.transpose(-1, -2))[:, :, 1:]], 2)


def interpolate(tab: torch.Tensor, u: torch.Tensor, phi: torch.Tensor, blend: str = "view") -> torch.Tensor:
    """Local forward M at table coordinates u (B, 4) and azimuth phi (B,): the quadrilinear
    blend of warp_ltc.tables.ltc_aniso_canonical (without its degenerate-cell fallback). A
    "local" table (view_to_local) is blended as stored, as that lookup does with R = I."""
    if blend == "local":
        phi = torch.zeros_like(phi)
    n = tab.shape[0]
    f = u.clamp(0, 1) * (n - 1)
    i0 = torch.clamp(f.long(), max=n - 2)
    f = f - i0
    r = _rot_t(phi)
    rt = r.transpose(1, 2)
    out = 0.0
    for corner in np.ndindex(2, 2, 2, 2):
        c = torch.tensor(corner, device=u.device)
        idx = i0 + c
        x = tab[idx[:, 0], idx[:, 1], idx[:, 2], idx[:, 3]]
        if corner[2] == 0:
            x = torch.where((idx[:, 2] == 0)[:, None, None], rt @ x @ r, x)
        out = out + torch.where(c.bool(), f, 1 - f).prod(-1)[:, None, None] * x
    return r @ out @ rt


def table_coords(wo: np.ndarray, ax: np.ndarray, ay: np.ndarray, alpha_power: float | None = None,
                 lambda_power: float | None = None) -> np.ndarray:
    """Canonical-quadrant inputs (ax >= ay, wo_x, wo_y >= 0) -> the lookup's table coordinates
    (B, 4), as warp_ltc.tables.ltc_aniso_lookup computes them, on the axes of grid.py or given."""
    pa = grid.ANISO_POWER if alpha_power is None else alpha_power
    pl = grid.LAMBDA_POWER if lambda_power is None else lambda_power
    u1 = 1.0 / (grid.ANISO_N - 1)

    def first_node(v, v0):
        return np.where((v0 < u1) & (v < u1), np.maximum(v - v0, 0) / np.maximum(u1 - v0, 1e-30) * u1, v)

    t = np.sqrt(1 - np.maximum(np.clip(wo[:, 2], 0, 1), grid.COS_MIN))
    last = 1.0 - u1
    t = np.where(t > last, last + (t - last) / (np.sqrt(1 - grid.COS_MIN) - last) * u1, t)
    return np.stack([first_node(ax ** pa, grid.ALPHA_MIN ** pa),
                     first_node((ay / ax) ** pl, np.minimum((grid.ALPHA_MIN / ax) ** pl, 1.0)),
                     t, np.arctan2(wo[:, 1], wo[:, 0]) / (np.pi / 2)], -1)


def _polygon_term(wo, ax, ay, seed: int, device: str, polygons=None, cache=None):
    """training_lights (or `polygons`, given) as float32 torch tensors on `device`."""
    idx, poly, share = polygons if polygons is not None else training_lights(wo, ax, ay, seed, device, cache)
    return (torch.from_numpy(idx).long().to(device), torch.from_numpy(poly).float().to(device),
            torch.from_numpy(share).float().to(device))


def refine_table(view0: np.ndarray, n_random: int = 16000, side: int = 16, iters: int = REFINE_ITERS,
                 lr: float = REFINE_LR, seed: int = 11, device: str = "cpu", progress: bool = True,
                 points=None, polygons=None, irradiance_weight: float = IRRADIANCE_WEIGHT,
                 lobe_weight: float = LOBE_WEIGHT, loss: str | None = None,
                 share_power: float | None = None, share_mix: float | None = None, blend: str = "local",
                 tail_weight: float | None = None, targets_cache=None):
    """Stage 2 (module doc). Returns (the M table as stored: view frame, or local frame for
    blend "local"; objective before, after), objectives as dicts of the lobe and irradiance
    terms. `points` = (wo, ax, ay) replaces refinement_points (tests refit a neighbourhood);
    `polygons` = polygon_targets' output for those points replaces drawing them; `targets_cache`
    (see _polygon_term) keeps them between runs."""
    if blend not in ("view", "local"):
        raise ValueError(f"stage 2: blend must be 'view' or 'local', got {blend!r}")
    wo, ax, ay = points if points is not None else refinement_points(n_random, seed, view0.shape[0])
    u = torch.from_numpy(table_coords(wo, ax, ay)).float().to(device)
    phi = torch.from_numpy(np.arctan2(wo[:, 1], wo[:, 0])).float().to(device)
    t = stratified_lobe(wo, ax, ay, side, seed + 1, device)
    dirs, weight = t["dirs"], t["weight"]
    p = t["value"] / weight.mean(1, keepdim=True).clamp(min=1e-30)
    ok = torch.isfinite(p).all(1) & (weight.sum(1) > 0)
    # Very thin lobes are left out of the lobe term: 256 stratified samples misjudge them (as
    # the stage-1 polish's 1024 do), and refitted, their LTC left the lobe (polygon irradiance
    # median error 3 % -> 19 % where alpha_y / alpha_x < 0.03 and the polygon has >= 10 % of it).
    ok &= torch.from_numpy(ay / ax >= THIN_RATIO).to(device)
    idx, poly, share = (None,) * 3
    if irradiance_weight > 0:
        idx, poly, share = _polygon_term(wo, ax, ay, seed, device, polygons, targets_cache)
        pw = SHARE_POWER if share_power is None else share_power
        pweight = share ** pw
        mix = SHARE_MIX if share_mix is None else share_mix
        pweight = (1 - mix) + mix * pweight / pweight.mean()
    loss = IRRADIANCE_LOSS if loss is None else loss
    tw = TAIL_WEIGHT if tail_weight is None else tail_weight
    m0 = torch.from_numpy(view0).float().to(device)
    delta = torch.zeros_like(m0, requires_grad=True)
    eye = torch.eye(3, device=device)
    # The isotropic slice (lambda = 1, alpha_y = alpha_x) keeps its per-node fits: refitted, it
    # drifted from the isotropic lobe at grazing views (L1 0.12 against the iso table at
    # alpha 0.18), and its neighbours interpolate towards it, so it anchors them to GGX.
    free = torch.ones(view0.shape[:4] + (1, 1), device=device)
    free[:, -1] = 0.0 if HOLD_ISOTROPIC else 1.0
    free[0] = 0.0 if HOLD_ALPHA_MIN else free[0]
    free[:, :THIN_NODES] = 0.0  # v1.3 held the thin-lobe nodes too (see `ok`); v1.4 none

    def stored(view):
        return view_to_local(view) if blend == "local" else view

    def objective():
        m = interpolate(stored(table_symmetries(m0 @ (eye + delta * free))), u, phi, blend)
        minv = torch.linalg.inv(m)
        lobe = triangular_discrimination(ltc_density(minv, dirs), weight, p)
        out = {"lobe": torch.where(torch.linalg.det(m) > 0, lobe, torch.full_like(lobe, 2.0))[ok].mean()}
        if idx is not None:
            out["irradiance"] = (pweight * irradiance_error(ltc_polygon(minv[idx], poly), share, loss,
                                                            tail_weight=tw)).mean()
        return out

    def total(terms):
        return lobe_weight * terms["lobe"] + irradiance_weight * terms.get("irradiance", 0.0)

    opt = torch.optim.Adam([delta], lr=lr)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, iters)
    with torch.no_grad():
        before = {k: v.item() for k, v in objective().items()}
    for _ in tqdm(range(iters), desc="aniso table refit", disable=not progress, mininterval=2.0):
        opt.zero_grad()
        total(objective()).backward()
        opt.step()
        sched.step()
    with torch.no_grad():
        out = m0 @ (eye + delta * free)
        # A node the refit turned singular or inside-out (a degenerate, alpha_y ~ 0 corner that
        # no in-range query uses alone) goes back to its stage-1 value; lookups need det > 0.
        bad = ~(torch.linalg.det(out) > 0) | ~torch.isfinite(out).all(-1).all(-1)
        out[bad] = m0[bad]
        delta[bad] = 0.0
        out = stored(table_symmetries(out))
        after = {k: v.item() for k, v in objective().items()}
    return out.double().cpu().numpy(), before, after
