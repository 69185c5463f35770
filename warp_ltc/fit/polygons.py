"""Random polygonal lights and the float64 integral of the exact GGX lobe over them.

Shared by benchmarks/ltc_tables.py (its held-out test polygons, seeded there) and stage 2 of
the anisotropic fit (training polygons, drawn from the same distribution with other seeds), so
that the fit sees the kind of light the benchmark measures without ever seeing its polygons.
`lobe_integral` is a vectorised float64 MIS estimator of the same integral as the benchmark's
per-polygon `reference` (polygon-area sampling + VNDF sampling, balance heuristic).
"""

import numpy as np
from scipy.stats import qmc

from . import grid
from . import groundtruth as gt


def random_views(n: int, rng, aniso: bool):
    """Views and alphas as the benchmark draws them (alpha_x < alpha_y half of the time)."""
    t = rng.random(n)
    wo = grid.view_dir(grid.cos_from_t(t), rng.random(n) * 2 * np.pi)
    if aniso:
        ax, ay = grid.benchmark_alphas(rng.random(n), rng.random(n))
        swap = rng.random(n) < 0.5
        ax, ay = np.where(swap, ay, ax), np.where(swap, ax, ay)
    else:
        ax = ay = np.maximum(rng.random(n) ** 2, grid.ALPHA_MIN)
    return wo, ax, ay


def random_polygons(n: int, rng) -> np.ndarray:
    """Convex polygons (n, 4, 3) near unit distance, 20 % of their centres below the horizon,
    facing the point with a random tilt, sizes log-uniform in [0.03, 3]; half are triangles
    (the last vertex repeated). The distribution is invariant under the table's fold mirrors
    and the x/y swap, so it needs no folding when drawn for canonical-quadrant views."""
    c = rng.normal(size=(n, 3))
    c /= np.linalg.norm(c, axis=1, keepdims=True)
    c[:, 2] = np.abs(c[:, 2]) * np.where(rng.random(n) < 0.2, -0.3, 1.0)  # some below
    c /= np.linalg.norm(c, axis=1, keepdims=True)
    nrm = -c + 0.6 * rng.normal(size=(n, 3))  # facing the point, tilted
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    e1 = np.cross(nrm, rng.normal(size=(n, 3)))
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    e2 = np.cross(nrm, e1)
    size = np.exp(rng.uniform(np.log(0.03), np.log(3.0), (n, 1)))
    a = rng.uniform(0.3, 1.0, (n, 2)) * size
    quad = np.stack([-a[:, 0], a[:, 1] * rng.uniform(-0.5, 0.5, n)], -1)
    corners = np.stack([[-1, -1], [1, -1], [1, 1], [-1, 1]], 0)[None] * a[:, None]
    corners[:, :, 0] += corners[:, :, 1] * quad[:, 1:2] / a[:, 1:2]  # shear: parallelograms
    tri = rng.random(n) < 0.5
    corners[tri, 3] = corners[tri, 2]
    return c[:, None] + corners[..., :1] * e1[:, None] + corners[..., 1:] * e2[:, None]


def random_configs(n: int, rng, aniso: bool):
    """Views, alphas and convex polygons (n, 4, 3) at unit distance; triangles repeat a vertex."""
    wo, ax, ay = random_views(n, rng, aniso)
    return wo, ax, ay, random_polygons(n, rng)


def clip_below(poly: np.ndarray) -> np.ndarray:
    """Batched Sutherland-Hodgman clip of (B, m, 3) to z >= 0 -> (B, 2m, 3): empty slots repeat
    the previous kept vertex (zero-length edges, zero-area fan triangles); all-below rows are 0."""
    a, b = poly, np.roll(poly, -1, 1)
    za, zb = a[..., 2:], b[..., 2:]
    cross = (za >= 0) != (zb >= 0)
    x = a + (b - a) * (za / np.where(cross, za - zb, 1.0))
    pts = np.stack([a, x], 2).reshape(len(poly), -1, 3)
    ok = np.stack([za[..., 0] >= 0, cross[..., 0]], 2).reshape(len(poly), -1)
    k = np.arange(ok.shape[1])
    last = np.maximum.accumulate(np.where(ok, k, -1), axis=1)
    last = np.where(last < 0, np.where(ok, k, -1).max(1, keepdims=True), last)
    out = np.take_along_axis(pts, np.maximum(last, 0)[..., None], 1)
    return np.where(ok.any(1)[:, None, None], out, 0.0)


def _area_samples(p: np.ndarray, u: np.ndarray):
    """Uniform points on the fan triangulation of the clipped convex polygons p (B, S, 3) for
    u (B, N, 3) in [0, 1)^3; returns points (B, N, 3), total area (B,), unit normal (B, 3)."""
    v0, v1, v2 = p[:, :1], p[:, 1:-1], p[:, 2:]
    cr = np.cross(v1 - v0, v2 - v0)
    areas = 0.5 * np.linalg.norm(cr, axis=-1)
    area = areas.sum(1)
    nrm = cr.sum(1)
    nhat = nrm / np.maximum(np.linalg.norm(nrm, axis=-1, keepdims=True), 1e-300)
    cdf = np.cumsum(areas, 1) / np.maximum(area, 1e-300)[:, None]
    k = np.minimum((u[..., :1] > cdf[:, None, :]).sum(-1), areas.shape[1] - 1)
    r1, r2 = np.sqrt(u[..., 1:2]), u[..., 2:]
    tri = [np.take_along_axis(v, k[..., None], 1) for v in (np.broadcast_to(v0, v1.shape), v1, v2)]
    x = (1 - r1) * tri[0] + r1 * (1 - r2) * tri[1] + r1 * r2 * tri[2]
    return x, area, nhat


def lobe_integral(wo, ax, ay, poly, n_log2: int = 10, seed: int = 0, chunk: int = 256,
                  workers: int = 1) -> np.ndarray:
    """int over each polygon (above the horizon) of the GGX lobe D G2 / (4 cos_o): float64 MIS of
    2^n_log2 polygon-area and as many VNDF samples (Sobol points, a random shift per polygon).
    `workers` > 1 spreads the polygons over that many threads; the result does not change."""
    pa = qmc.Sobol(3, seed=seed).random_base2(n_log2)
    pb = qmc.Sobol(2, seed=seed + 1).random_base2(n_log2)
    rng = np.random.default_rng(seed + 2)
    shift = np.zeros((len(wo), 5))
    for s in range(0, len(wo), chunk):  # drawn in chunk order, whoever integrates them
        b = len(shift[s:s + chunk])
        shift[s:s + chunk, :3], shift[s:s + chunk, 3:] = rng.random((b, 3)), rng.random((b, 2))
    args = (wo, ax, ay, poly, shift)
    if workers <= 1 or len(wo) <= chunk:
        return _range_integral(*args, pa, pb, chunk)
    from concurrent.futures import ThreadPoolExecutor

    # Threads, not processes: numpy's array operations release the GIL, and a thread pool needs
    # no `if __name__ == "__main__"` guard in the caller's script nor a fork beside torch's threads.
    step = -(-len(wo) // (4 * workers * chunk)) * chunk
    parts = [[a[s:s + step] for a in args] for s in range(0, len(wo), step)]
    with ThreadPoolExecutor(workers) as pool:
        return np.concatenate(list(pool.map(lambda part: _range_integral(*part, pa, pb, chunk), parts)))


def _range_integral(wo, ax, ay, poly, shift, pa, pb, chunk) -> np.ndarray:
    """lobe_integral over consecutive polygons, with their Sobol shifts (B, 5) given."""
    out = np.zeros(len(wo))
    for s in range(0, len(wo), chunk):
        sl = slice(s, s + chunk)
        p = clip_below(poly[sl])
        b = len(p)
        ua = (pa[None] + shift[sl, None, :3]) % 1.0
        ub = (pb[None] + shift[sl, None, 3:]) % 1.0
        x, area, nhat = _area_samples(p, ua)
        w_o, a_x, a_y = wo[sl, None], ax[sl, None], ay[sl, None]
        wi, _, _ = gt.sample_lobe(w_o, a_x, a_y, ub[..., 0], ub[..., 1])
        den = np.einsum("bnj,bj->bn", wi, nhat)
        t = np.einsum("bj,bj->b", nhat, p[:, 0])[:, None] / np.where(np.abs(den) > 1e-300, den, 1e-300)
        xb = t[..., None] * wi
        edges = np.roll(p, -1, 1) - p
        side = np.einsum("bej,bnej->bne", np.cross(edges, nhat[:, None]), xb[:, :, None] - p[:, None])
        inside = (t > 0) & np.all(side <= 1e-12 * area[:, None, None], axis=-1)
        total = np.zeros(b)
        for pts, mask in ((x, np.ones(x.shape[:2], bool)), (xb, inside)):
            d2 = (pts * pts).sum(-1)
            w = pts / np.sqrt(np.maximum(d2, 1e-300))[..., None]
            pdf_a = d2 / np.maximum(area[:, None] * np.abs(np.einsum("bnj,bj->bn", w, nhat)), 1e-300)
            pdf_b = gt.lobe_pdf(w_o, w, a_x, a_y)
            f = np.where(mask, gt.lobe(w_o, w, a_x, a_y), 0.0)
            total += (f / (pts.shape[1] * np.maximum(pdf_a + pdf_b, 1e-300))).sum(1)
        out[sl] = np.where(area > 0, total, 0.0)
    return out


# Extra MIS samples (log2) for the training lights of narrow lobes, by sqrt(alpha_x alpha_y):
# their 2 x 2^8-sample targets were noisy enough to mislead stage 2 (RESULTS.md, v1.5).
LOW_ALPHA_EXTRA_LOG2 = ((0.01, 4), (0.05, 3), (0.2, 2))


def polygon_targets(wo, ax, ay, per_point: int, seed: int, n_log2: int = 10,
                    min_share: float = 1e-3, device: str = "cpu", low_alpha_extra=LOW_ALPHA_EXTRA_LOG2,
                    workers: int | None = None):
    """Training lights for stage 2 of the anisotropic fit: `per_point` random polygons for each
    point (canonical-quadrant wo, ax >= ay), their shape-only integrals E / magnitude (float64
    MIS, `lobe_integral`, with 2^extra times the samples where sqrt(ax ay) < a bound of
    `low_alpha_extra`, the first bound that holds), and the kept ones: those receiving
    >= min_share of the lobe, as the benchmark keeps. Drawn with numpy's default_rng(seed); the
    fit passes seeds far from the benchmark's (3 for iso, 4 for aniso), so the benchmark's
    polygons stay held out. The integrals run on `workers` threads (default: one per core).
    Returns (point index (K,), polygons (K, 4, 3), E / magnitude (K,))."""
    import os

    from .targets import magnitude_fresnel

    rng = np.random.default_rng(seed)
    idx = np.repeat(np.arange(len(wo)), per_point)
    poly = random_polygons(len(idx), rng)
    w_o, a_x, a_y = wo[idx], ax[idx], ay[idx]
    extra = np.zeros(len(idx), int)
    for bound, more in sorted(low_alpha_extra, reverse=True):  # the tightest bound last, so it wins
        extra[np.sqrt(a_x * a_y) < bound] = more
    e = np.zeros(len(idx))
    for more in np.unique(extra):
        sel = extra == more
        e[sel] = lobe_integral(w_o[sel], a_x[sel], a_y[sel], poly[sel], n_log2 + more, seed,
                               chunk=max(16, 256 >> more), workers=workers or os.cpu_count() or 1)
    mag, _ = magnitude_fresnel(wo, ax, ay, 64, seed + 1, device)
    share = e / mag[idx]
    keep = share >= min_share
    return idx[keep], poly[keep], share[keep]
