"""The LTC integral over polygons, differentiable in torch (Heitz et al. 2016), for fitting.

E_ltc(Minv, P) = |form factor of Minv P clipped to z >= 0|, the same quantity as
warp_ltc.polygon and the benchmark's `ltc_energy`, batched with fixed shapes so that it runs
through autograd: a polygon of m vertices is clipped by Sutherland-Hodgman into 2m slots
(each edge emits its start if kept and its crossing if it crosses), and an empty slot repeats
the previous kept vertex. A repeated vertex makes a zero-length edge whose integral is exactly
0, so no compaction is needed. The guards (`_EPS`) only act on such edges and on polygons
wholly below the horizon, so that gradients stay finite there and exact elsewhere.
"""

import math

import torch

_EPS = 1e-12
COUNT_TAU = 0.055  # 'count_sqrt_over': soft count of lights whose relative error exceeds this ...
COUNT_WIDTH = 0.01  # ... through a sigmoid this wide


def clip_horizon(v: torch.Tensor) -> torch.Tensor:
    """(B, m, 3) closed polygons -> (B, 2m, 3) clipped to z >= 0, padded by repetition (module
    doc). Rows with no vertex above the horizon come back as zeros."""
    a, b = v, torch.roll(v, -1, 1)
    za, zb = a[..., 2:], b[..., 2:]
    cross = (za >= 0) != (zb >= 0)
    den = torch.where(cross, za - zb, torch.ones_like(za))
    x = a + (b - a) * torch.where(cross, za / den, torch.zeros_like(za))
    pts = torch.stack([a, x], 2).reshape(v.shape[0], -1, 3)
    ok = torch.stack([za[..., 0] >= 0, cross[..., 0]], 2).reshape(v.shape[0], -1)
    k = torch.arange(ok.shape[1], device=v.device).expand_as(ok)
    idx = torch.where(ok, k, torch.full_like(k, -1))
    last = torch.cummax(idx, 1).values
    last = torch.where(last < 0, idx.max(1, keepdim=True).values, last)  # wrap to the last kept
    out = torch.gather(pts, 1, last.clamp(min=0)[..., None].expand(-1, -1, 3))
    return out * ok.any(1)[:, None, None]


def _unit(v: torch.Tensor) -> torch.Tensor:
    return v / torch.sqrt((v * v).sum(-1, keepdim=True).clamp(min=_EPS * _EPS))


def form_factor(v: torch.Tensor) -> torch.Tensor:
    """Signed Lambert form factor of closed polygons (B, S, 3) lying above the horizon: the sum
    of edge integrals acos(u . w) (u x w)_z / |u x w| / (2 pi). theta / sin(theta) is bounded
    (~1) for the zero-length edges, whose (u x w)_z = 0 then gives exactly 0."""
    u = _unit(v)
    w = torch.roll(u, -1, 1)
    cr = torch.cross(u, w, dim=-1)
    s = torch.sqrt((cr * cr).sum(-1).clamp(min=_EPS * _EPS))
    return (torch.atan2(s, (u * w).sum(-1)) / s * cr[..., 2]).sum(-1) / (2 * math.pi)


def ltc_polygon(minv: torch.Tensor, poly: torch.Tensor) -> torch.Tensor:
    """LTC integrals (B,) of polygons poly (B, m, 3) for inverse matrices minv (B, 3, 3)."""
    return form_factor(clip_horizon(torch.einsum("bij,bmj->bmi", minv, poly))).abs()


def irradiance_error(e_ltc: torch.Tensor, e: torch.Tensor, kind: str = "sqrt_over",
                     floor: float = 1e-4, tail_weight: float = 1.0) -> torch.Tensor:
    """Per-polygon error of LTC integrals against targets e (> 0), from d = log((E_ltc + floor)
    / (E + floor)), which stays differentiable where the LTC misses the polygon (E_ltc = 0).
    'log': |d|, over- and underestimates alike (a relative error is bounded by 1 below and
    unbounded above). 'sqrt': |d|^(1/2), which weighs the typical polygon more than the worst
    (on the benchmark: median 7.3 -> 6.7 %). 'sqrt_over': that plus max(d, 0), as the worst
    errors are the LTC's overestimates of the lobe's tails (p99 292 -> 220 %). 'relative': the
    benchmark's |E_ltc - E| / E, for reference. 'count_sqrt_over': 'sqrt_over' plus a soft count
    of the lights whose relative error exceeds COUNT_TAU (sigmoid of width COUNT_WIDTH): the
    median error is what that count lowers, which 'sqrt_over' alone trades for the tails
    (`tail_weight` scales the 'sqrt_over' part)."""
    if kind == "relative":
        return (e_ltc - e).abs() / e
    if kind == "count_sqrt_over":
        count = torch.sigmoid(((e_ltc - e).abs() / e - COUNT_TAU) / COUNT_WIDTH)
        return count + tail_weight * irradiance_error(e_ltc, e, "sqrt_over", floor)
    d = torch.log(e_ltc + floor) - torch.log(e + floor)
    if kind == "log":
        return d.abs()
    if kind == "quart_over":  # |d|^(1/4) + max(d, 0): the typical polygon weighs more still
        return (d * d + 1e-6) ** 0.125 + d.clamp(min=0.0)
    root = (d * d + 1e-6) ** 0.25  # |d|^(1/2), smooth at 0
    return root + d.clamp(min=0.0) if kind == "sqrt_over" else root
