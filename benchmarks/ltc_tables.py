"""LTC table quality against the published tables (../shared/reference, comparison only).

Metrics (float64 ground truth; the LTC side goes through warp_ltc.tables' Warp lookups):
  lobe L1   int |LTC - normalised GGX lobe| over the sphere (groundtruth.lobe_l1), at grid
            nodes and off grid (cell centres, random points; each random point also against the
            blend of its cell's node errors, the on-grid reference for the same lobes);
  irradiance  for random triangles/quads (some partly below the horizon), |E_ltc - E| / E with
            E = int_P lobe by MIS of polygon-area and VNDF sampling (Sobol points), and
            E_ltc = magnitude * |form factor of Minv P clipped to z > 0| (Heitz 2016).
            Polygons receiving < 0.1% of the lobe's energy are left out (relative error is
            meaningless there). "shape" variants divide both sides by the exact magnitude.
            The polygons (warp_ltc.fit.polygons.random_configs, seeds 3 iso / 4 aniso) are held
            out: stage 2 of the aniso fit trains on the same distribution with other seeds.
            With --ratio, each table also with the renderer's warp_ltc.ltc_ratio correction
            ("<name>+ratio" rows, shape only: the exact magnitude stands in for the table's).
Usage: python benchmarks/ltc_tables.py [--polygons 10000] [--ratio] [--out benchmarks/plots]
"""

import argparse
import json
import time
from pathlib import Path

import numpy as np
import warp as wp
from scipy.stats import qmc

from warp_ltc import tables
from warp_ltc.ltc_ratio import ltc_ratio
from warp_ltc.polygon import clipped_loop_vec_begin, clipped_loop_vector
from warp_ltc.shade import quad_loop
from warp_ltc.fit import grid
from warp_ltc.fit import groundtruth as gt
from warp_ltc.fit.polygons import random_configs  # shared with the fit, which draws other seeds

REF = Path(__file__).resolve().parents[2] / "shared" / "reference"
MIN_SHARE = 1e-3


# ---- published tables, for comparison only ----------------------------------------------
class HeitzTable:
    """Heitz's ltc_1 (a, b, c, d) is Minv = [[a, 0, c], [0, 1, 0], [b, 0, d]] in our row-major
    order (the transpose of the README's reading: lobe L1 0.066 vs 1.34 at 64 random points).
    Looked up as his shader does: bilinear at (sqrt(1 - cos), roughness) * 63, then turned to
    the view azimuth like ltc_iso_lookup."""

    def __init__(self):
        d = np.load(REF / "heitz2016_ggx_ltc.npz")
        self.coef = d["ltc_1"][..., [0, 2, 1, 3]].astype(np.float64)
        self.amp = d["ltc_2"][..., :2].astype(np.float64)

    def lookup(self, wo: np.ndarray, alpha: np.ndarray):
        u = np.stack([np.sqrt(1 - np.clip(wo[:, 2], 0, 1)), np.sqrt(alpha)], -1) * 63
        i0 = np.minimum(u.astype(int), 62)
        f = u - i0
        coef, amp = 0.0, 0.0
        for c in np.ndindex(2, 2):
            w = np.prod(np.where(np.array(c), f, 1 - f), -1)[:, None]
            coef = coef + w * self.coef[i0[:, 0] + c[0], i0[:, 1] + c[1]]
            amp = amp + w * self.amp[i0[:, 0] + c[0], i0[:, 1] + c[1]]
        m = np.zeros((len(wo), 3, 3))
        m[:, [0, 0, 2, 2], [0, 2, 0, 2]] = coef
        m[:, 1, 1] = 1.0
        phi = np.arctan2(wo[:, 1], wo[:, 0])
        r = np.zeros_like(m)
        r[:, 0, 0], r[:, 0, 1], r[:, 1, 0], r[:, 1, 1], r[:, 2, 2] = (np.cos(phi), -np.sin(phi),
                                                                      np.sin(phi), np.cos(phi), 1)
        return r @ m @ np.swapaxes(r, 1, 2), amp[:, 0], amp[:, 1]


def lookup_iso(tab, wo, alpha):
    """Ours through the Warp lookup, Heitz's through HeitzTable."""
    if isinstance(tab, HeitzTable):
        return tab.lookup(wo, alpha)
    return tables.lookup_iso(tab, wo, alpha)


def kt_minv(wo: np.ndarray, ax: np.ndarray, ay: np.ndarray) -> np.ndarray:
    """KT 2022's table (forward M, alpha/lambda/theta/phi axes, quadrilinear in M) with the same
    folding as ours; returns local-frame Minv. Convention checked by lobe L1 at 64 random
    points: w = normalize(M c) with M as stored and alpha_x along x gives a median of 0.15;
    M transposed 1.35, alpha_x along y 0.88."""
    m = np.load(REF / "kt2022_aniso_ltc" / "alpha_lambda_theta_phi.npy").astype(np.float64)
    swap = ax < ay
    ax, ay = np.where(swap, ay, ax), np.where(swap, ax, ay)
    w = np.where(swap[:, None], wo[:, [1, 0, 2]], wo)
    s = np.tile(np.eye(3), (len(wo), 1, 1))
    s[swap] = np.eye(3)[[1, 0, 2]]
    s[:, 0] *= np.where(w[:, :1] < 0, -1, 1)
    s[:, 1] *= np.where(w[:, 1:2] < 0, -1, 1)
    wc = np.abs(w)
    return np.linalg.inv(quadrilinear(m, kt_coords(wc, ax, ay))) @ s


def kt_coords(wo: np.ndarray, ax: np.ndarray, ay: np.ndarray) -> np.ndarray:
    """KT 2022's table coordinates in [0, 1]^4 (alpha, lambda, theta, phi linear) of
    canonical-quadrant inputs."""
    theta, phi = np.arccos(np.clip(wo[:, 2], 0, 1)), np.arctan2(wo[:, 1], wo[:, 0])
    return np.stack([ax, ay / ax, theta / (0.9999 * np.pi / 2), phi / (np.pi / 2)], -1)


def quadrilinear(table: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Blend of an (n, n, n, n, ...) node table at coordinates u (B, 4) in [0, 1]."""
    n = table.shape[0]
    f = np.clip(u, 0, 1) * (n - 1)
    i0 = np.minimum(f.astype(int), n - 2)
    f -= i0
    out = 0.0
    for corner in np.ndindex(2, 2, 2, 2):
        c = np.array(corner)
        wgt = np.prod(np.where(c, f, 1 - f), -1).reshape((-1,) + (1,) * (table.ndim - 4))
        out = out + wgt * table[tuple((i0 + c).T)]
    return out


# ---- polygons and ground truth -------------------------------------------------------------
def clip_z(poly: np.ndarray) -> np.ndarray:
    """Sutherland-Hodgman clip of one polygon (m, 3) to z >= 0; may return fewer than 3."""
    out = []
    for a, b in zip(poly, np.roll(poly, -1, 0)):
        if a[2] >= 0:
            out.append(a)
        if (a[2] >= 0) != (b[2] >= 0):
            out.append(a + (b - a) * (a[2] / (a[2] - b[2])))
    return np.array(out).reshape(-1, 3)


def form_factor(poly: np.ndarray) -> float:
    """Cosine integral over a spherical polygon above z = 0 (edge integral, float64)."""
    p = clip_z(poly)
    if len(p) < 3:
        return 0.0
    u = p / np.linalg.norm(p, axis=1, keepdims=True)
    v = np.roll(u, -1, 0)
    cr = np.cross(u, v)
    s = np.linalg.norm(cr, axis=1)
    ok = s > 1e-15
    ang = np.arctan2(s[ok], (u * v).sum(1)[ok])
    return abs(float((ang * cr[ok, 2] / s[ok]).sum()) / (2 * np.pi))


def _fan(p: np.ndarray) -> np.ndarray:
    """(3, 3, 3): up to 3 fan triangles of a clipped polygon (<= 5 vertices), padded."""
    tri = np.zeros((3, 3, 3))
    for k in range(min(len(p) - 2, 3)):
        tri[k] = p[[0, k + 1, k + 2]]
    return tri


def reference(wo, ax, ay, poly, n_log2=11, seed=0) -> np.ndarray:
    """int over the polygon (above the horizon) of the GGX lobe, float64 MIS estimate."""
    pa = qmc.Sobol(3, seed=seed).random_base2(n_log2)
    pb = qmc.Sobol(2, seed=seed + 1).random_base2(n_log2)
    rng = np.random.default_rng(seed + 2)
    out = np.zeros(len(wo))
    for i in range(len(wo)):
        if i % 2000 == 0:
            log(f"  polygon {i}")
        p = clip_z(poly[i])
        if len(p) < 3:
            continue
        tri = _fan(p)
        nrm = np.cross(p[1] - p[0], p[2] - p[0])
        for k in range(3, len(p)):
            nrm += np.cross(p[k - 1] - p[0], p[k] - p[0])
        area_v = 0.5 * np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        areas = np.linalg.norm(area_v, axis=1)
        area, nhat = areas.sum(), nrm / np.linalg.norm(nrm)
        ua, ub = (pa + rng.random(3)) % 1.0, (pb + rng.random(2)) % 1.0
        # A: uniform by area
        k = np.minimum(np.searchsorted(np.cumsum(areas) / area, ua[:, 0]), 2)
        r1, r2 = np.sqrt(ua[:, 1]), ua[:, 2]
        x = ((1 - r1)[:, None] * tri[k, 0] + (r1 * (1 - r2))[:, None] * tri[k, 1]
             + (r1 * r2)[:, None] * tri[k, 2])
        # B: VNDF, then the hit on the light's plane and a convex inside test
        wi, _, _ = gt.sample_lobe(wo[i], ax[i], ay[i], ub[:, 0], ub[:, 1])
        t = (nhat @ p[0]) / np.where(np.abs(wi @ nhat) > 1e-300, wi @ nhat, 1e-300)
        xb = t[:, None] * wi
        edges = np.roll(p, -1, 0) - p
        inside = (t > 0) & np.all(np.einsum("ej,nej->ne", np.cross(edges, nrm),
                                            xb[:, None] - p[None]) <= 1e-12 * area, axis=1)
        total = 0.0
        for pts, mask in ((x, np.ones(len(x), bool)), (xb, inside)):
            d2 = (pts * pts).sum(1)
            w = pts / np.sqrt(d2)[:, None]
            pdf_a = d2 / (area * np.maximum(np.abs(w @ nhat), 1e-300))
            pdf_b = gt.lobe_pdf(wo[i], w, ax[i], ay[i])
            f = np.where(mask, gt.lobe(wo[i], w, ax[i], ay[i]), 0.0)
            total += (f / (len(pts) * (pdf_a + pdf_b))).sum()
        out[i] = total
    return out


# ---- metrics ---------------------------------------------------------------------------------
def ltc_energy(minv: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """|form factor| of each polygon transformed by its Minv (LTC integral over the polygon)."""
    return np.array([form_factor(p @ m.T) for m, p in zip(minv, poly)])


@wp.kernel
def ratio_kernel(minv: wp.array[wp.mat33], wo: wp.array[wp.vec3], ax: wp.array[float], ay: wp.array[float],
                 mag: wp.array[float], a: wp.array[wp.vec3], b: wp.array[wp.vec3], c: wp.array[wp.vec3],
                 d: wp.array[wp.vec3], out: wp.array[wp.vec4]):
    """(LTC integral of quad a b c d in either winding, the same times ltc_ratio's factor, |F|,
    the factor) with F0 = 1 and the magnitude `mag` (so the lobe is p / mag)."""
    i = wp.tid()
    f = clipped_loop_vector(quad_loop(clipped_loop_vec_begin(), minv[i], a[i], b[i], c[i], d[i]))
    if f[2] < 0.0:
        f = clipped_loop_vector(quad_loop(clipped_loop_vec_begin(), minv[i], a[i], d[i], c[i], b[i]))
    k = ltc_ratio(f, wp.inverse(minv[i]), wo[i], ax[i], ay[i], wp.vec3(1.0), wp.vec3(mag[i]))
    out[i] = wp.vec4(f[2], f[2] * k[0], wp.length(f), k[0])


def ltc_ratio_energy(minv, wo, ax, ay, mag, poly) -> np.ndarray:
    """ltc_energy with the renderer's ratio correction (float32, on the CPU): ratio_kernel's
    (n, 4) rows, column 1 the corrected integral."""
    arr = lambda x, t: wp.array(np.ascontiguousarray(x, np.float32), dtype=t, device="cpu")  # noqa: E731
    out = wp.zeros(len(wo), dtype=wp.vec4, device="cpu")
    wp.launch(ratio_kernel, len(wo), [arr(minv, wp.mat33), arr(wo, wp.vec3), arr(ax, float), arr(ay, float),
                                      arr(mag, float), *(arr(poly[:, k], wp.vec3) for k in range(4)), out], device="cpu")
    return out.numpy().astype(np.float64)


def percentiles(err: np.ndarray) -> dict:
    return {f"p{q}": float(np.percentile(err, q)) for q in (50, 90, 99)} | {"n": int(err.size)}


def irradiance(n: int, aniso: bool, iso_tabs: dict, aniso_tab, seed: int, compare: bool = True,
               ratio: bool = False) -> dict:
    rng = np.random.default_rng(seed)
    wo, ax, ay, poly = random_configs(n, rng, aniso)
    t0 = time.perf_counter()
    log(f"reference irradiance for {n} polygons")
    ref = reference(wo, ax, ay, poly, seed=seed)
    mag_exact = lobe_mag(wo, ax, ay)
    np.seterr(invalid="ignore", divide="ignore")  # empty polygons give 0 / 0, then are dropped
    k = min(300, n)  # reference noise: a second, independent estimate of a subset
    ref2 = reference(wo[:k], ax[:k], ay[:k], poly[:k], seed=seed + 100)
    keep = ref >= MIN_SHARE * mag_exact
    res = {"reference_seconds": time.perf_counter() - t0, "kept": int(keep.sum()), "total": n,
           "reference_noise": percentiles((np.abs(ref2 - ref[:k]) / ref[:k])[keep[:k]])}
    cands = {}
    if aniso:
        m, mag, _ = tables.lookup_aniso(aniso_tab, wo, ax, ay)
        cands["ours"] = (m, mag)
        if compare:  # the published table, from ../shared/reference
            cands["kt2022"] = (kt_minv(wo, ax, ay), None)
    else:
        for name, tab in iso_tabs.items():
            m, mag, _ = lookup_iso(tab, wo, ax)
            cands[name] = (m, mag)
    for name, (m, mag) in cands.items():
        e = ltc_energy(m.astype(np.float64), poly)
        res[name + "_shape"] = percentiles(np.abs(e - ref / mag_exact)[keep] / (ref / mag_exact)[keep])
        if ratio:
            er = ltc_ratio_energy(m, wo, ax, ay, mag_exact, poly)[:, 1]
            res[name + "+ratio_shape"] = percentiles(np.abs(er - ref / mag_exact)[keep] / (ref / mag_exact)[keep])
        if mag is not None:
            res[name] = percentiles(np.abs(mag * e - ref)[keep] / ref[keep])
    return res


def lobe_mag(wo, ax, ay) -> np.ndarray:
    """Lobe integrals (float64 MC, 2^14 samples) for lobe_l1, computed once per point set."""
    return np.concatenate([gt.magnitude(wo[s:s + 256], ax[s:s + 256], ay[s:s + 256], 1 << 14, s)[0]
                           for s in range(0, len(wo), 256)])


def lobe_l1_chunked(minv, wo, ax, ay, mag, n=2048) -> np.ndarray:
    log(f"lobe L1 at {len(wo)} points")
    return np.concatenate([gt.lobe_l1(minv[s:s + 256], wo[s:s + 256], ax[s:s + 256],
                                      ay[s:s + 256], n=n, seed=s, mag=mag[s:s + 256])
                           for s in range(0, len(wo), 256)])


def log(msg: str) -> None:
    print(time.strftime("%H:%M:%S"), msg, flush=True)


def iso_lobe_maps(tabs: dict) -> dict:
    """L1 at the 64x64 nodes and the 63x63 cell centres, for each table."""
    u = np.arange(64) / 63
    pts = {"nodes": u, "centres": (u[:-1] + u[1:]) / 2}
    out = {}
    for where, v in pts.items():
        t, r = np.meshgrid(v, v, indexing="ij")
        wo, alpha = grid.view_dir(grid.cos_from_t(t.ravel())), np.maximum(r.ravel() ** 2, grid.ALPHA_MIN)
        mag = lobe_mag(wo, alpha, alpha)
        for name, tab in tabs.items():
            m = lookup_iso(tab, wo, alpha)[0].astype(np.float64)
            out[(name, where)] = lobe_l1_chunked(m, wo, alpha, alpha, mag).reshape(t.shape)
    return out


def aniso_lobe_errors(tab, n_random: int, seed: int) -> dict:
    """Our L1 at nodes, cell centres and random points; KT's at its own nodes and random points.
    The random points follow the benchmark's lobe distribution, not the nodes' (since v1.5 our
    axes are linear in alpha and ratio, which puts most nodes on wide lobes, where any LTC fits
    well): their on-grid reference, 'random_nodes', is each point's blend of the node errors at
    its cell's corners, in each table's own coordinates. Off-grid / on-grid is then
    random / random_nodes for the same lobes (and centres / nodes for the nodes' distribution)."""
    from warp_ltc.fit.refine import table_coords

    rng = np.random.default_rng(seed)
    u = np.arange(8) / 7
    c = (u[:-1] + u[1:]) / 2
    sets = {}
    for where, v in (("nodes", u), ("centres", c)):
        g = np.meshgrid(v, v, v, v, indexing="ij")
        sets[where] = [a.ravel() for a in g]
    sets["random"] = list(rng.random((4, n_random)))
    out = {}
    for where, (rx, lam, t, ph) in sets.items():
        # nodes and centres of our table's axes; random lobes from the fixed benchmark distribution
        ax, ay = grid.benchmark_alphas(rx, lam) if where == "random" else grid.aniso_alphas(rx, lam, tab.alpha_power, tab.lambda_power)
        wo = grid.view_dir(grid.cos_from_t(t), ph * np.pi / 2)
        m = tables.lookup_aniso(tab, wo, ax, ay)[0].astype(np.float64)
        mag = lobe_mag(wo, ax, ay)
        out[("ours", where)] = lobe_l1_chunked(m, wo, ax, ay, mag)
        if where != "centres":
            if where == "nodes":  # KT's own nodes: alpha, lambda, theta linear
                ax = np.maximum(rx, 1e-4)
                ay = np.maximum(rx * lam, 1e-4)
                wo = grid.view_dir(np.maximum(np.cos(t * 0.9999 * np.pi / 2), grid.COS_MIN), ph * np.pi / 2)
                mag = lobe_mag(wo, ax, ay)
            out[("kt2022", where)] = lobe_l1_chunked(kt_minv(wo, ax, ay), wo, ax, ay, mag)
        if where == "random":
            u = table_coords(wo, ax, ay, tab.alpha_power, tab.lambda_power)
            out[("ours", "random_nodes")] = quadrilinear(out[("ours", "nodes")].reshape((8,) * 4), u)
            out[("kt2022", "random_nodes")] = quadrilinear(out[("kt2022", "nodes")].reshape((8,) * 4), kt_coords(wo, ax, ay))
    return out


# ---- report ----------------------------------------------------------------------------------
def _iso_plot(plt, iso_maps: dict, out: Path) -> None:
    fig, axs = plt.subplots(1, 3, figsize=(13, 4), constrained_layout=True)
    ours, heitz = iso_maps[("ours", "nodes")], iso_maps[("heitz2016", "nodes")]
    for a, img, title in ((axs[0], ours, "ours"), (axs[1], heitz, "Heitz 2016")):
        im = a.imshow(img, origin="lower", extent=[0, 1, 0, 1], vmin=0, vmax=0.6, cmap="magma")
        a.set(title=f"iso lobe L1, {title}", xlabel="roughness", ylabel="sqrt(1 - cos theta)")
    fig.colorbar(im, ax=axs[:2])
    im = axs[2].imshow(ours - heitz, origin="lower", extent=[0, 1, 0, 1], cmap="RdBu_r",
                       vmin=-0.2, vmax=0.2)
    axs[2].set(title="ours - Heitz (blue: ours better)", xlabel="roughness")
    fig.colorbar(im, ax=axs[2])
    fig.savefig(out / "ltc_iso_lobe_l1.png", dpi=110)


def plots(iso_maps: dict | None, aniso_tab, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    if iso_maps is not None:
        _iso_plot(plt, iso_maps, out)
    if aniso_tab is not None:
        u = np.arange(8) / 7
        fig, axs = plt.subplots(1, 4, figsize=(16, 4), constrained_layout=True)
        for a, (j, l) in zip(axs, ((7, 0), (4, 0), (4, 4), (1, 7))):
            rx, t = np.meshgrid(u, u, indexing="ij")
            ax, ay = grid.aniso_alphas(rx.ravel(), np.full(rx.size, u[j]), aniso_tab.alpha_power, aniso_tab.lambda_power)
            wo = grid.view_dir(grid.cos_from_t(t.ravel()), np.full(rx.size, u[l] * np.pi / 2))
            m = tables.lookup_aniso(aniso_tab, wo, ax, ay)[0].astype(np.float64)
            img = lobe_l1_chunked(m, wo, ax, ay, lobe_mag(wo, ax, ay)).reshape(8, 8).T
            im = a.imshow(img, origin="lower", extent=[0, 1, 0, 1], vmin=0, vmax=0.6, cmap="magma")
            a.set(title=f"aniso L1, lambda={u[j]:.2f}, phi={u[l] * 90:.0f} deg",
                  xlabel="roughness_x", ylabel="sqrt(1 - cos theta)")
        fig.colorbar(im, ax=axs)
        fig.savefig(out / "ltc_aniso_lobe_l1.png", dpi=110)
    plt.close("all")


def summary(maps: dict) -> dict:
    return {f"{k[0]}/{k[1]}": {"mean": float(v.mean()), "p50": float(np.median(v)),
                               "p90": float(np.percentile(v, 90)), "max": float(v.max())}
            for k, v in maps.items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--polygons", type=int, default=10000)
    ap.add_argument("--lobe-random", type=int, default=2000)
    ap.add_argument("--skip-aniso", action="store_true")
    ap.add_argument("--skip-iso", action="store_true")
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "plots")
    ap.add_argument("--ratio", action="store_true", help="also each table with warp_ltc.ltc_ratio's correction")
    ap.add_argument("--aniso-table", type=Path, default=None, help="a candidate .npz instead of the shipped ltc_aniso.npz")
    args = ap.parse_args()
    wp.config.log_level = wp.LOG_WARNING
    iso_tabs = {"ours": tables.load_iso_table(), "heitz2016": HeitzTable()}
    aniso_tab = None if args.skip_aniso else tables.load_aniso_table(path=args.aniso_table)
    report = {"date": time.strftime("%Y-%m-%d %H:%M")}
    t0 = time.perf_counter()
    iso_maps = None
    if not args.skip_iso:
        iso_maps = iso_lobe_maps(iso_tabs)
        report["iso_lobe_l1"] = summary(iso_maps)
        report["iso_irradiance"] = irradiance(args.polygons, False, iso_tabs, None, args.seed, ratio=args.ratio)
    if aniso_tab is not None:
        report["aniso_lobe_l1"] = summary(aniso_lobe_errors(aniso_tab, args.lobe_random, args.seed))
        report["aniso_irradiance"] = irradiance(args.polygons, True, {}, aniso_tab, args.seed + 1, ratio=args.ratio)
    plots(iso_maps, aniso_tab, args.out)
    report["seconds"] = time.perf_counter() - t0
    text = json.dumps(report, indent=1)
    name = "ltc_tables" + ("_iso" if args.skip_aniso else "") + ("_aniso" if args.skip_iso else "") + ("_ratio" if args.ratio else "")
    (args.out / f"{name}.json").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
