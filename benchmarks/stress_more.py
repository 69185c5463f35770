"""Stress sections beyond polygons: hair BSDF extremes, LTC lookups at and past their clamps,
and scene scale/offset invariance. Used by benchmarks.stress."""

from __future__ import annotations

import numpy as np
import warp as wp

from warp_hair.bsdf import HairMaterial, hair_bsdf_eval, hair_bsdf_pdf, hair_bsdf_sample, hair_bsdf_setup


@wp.kernel
def hair_extremes_kernel(seed: int, bad: wp.array[wp.int32]):
    """Random queries with h, theta and beta pushed to and past their limits; counts results
    that are NaN, Inf or negative (f, pdf) or unnormalised (sampled wi)."""
    i = wp.tid()
    rng = wp.rand_init(seed, i)
    m = HairMaterial()
    pick = wp.randi(rng) % 4
    m.beta_m = wp.where(pick == 0, 0.0, wp.where(pick == 1, 1.5, wp.randf(rng, 0.005, 1.0)))
    m.beta_n = wp.where(pick == 2, 0.0, wp.where(pick == 3, 1.5, wp.randf(rng, 0.005, 1.0)))
    m.eta = wp.randf(rng, 1.0, 2.0)
    m.alpha = wp.randf(rng, -10.0, 10.0)
    m.sigma_a = wp.vec3(wp.randf(rng, 0.0, 50.0), 0.0, wp.randf(rng, 0.0, 1.0e3))
    h = wp.where(wp.randi(rng) % 3 == 0, wp.where(wp.randf(rng) < 0.5, -1.0, 1.0), wp.randf(rng, -1.0, 1.0))
    b = hair_bsdf_setup(m, h)
    # Directions including exactly +-90 degrees from the fibre's normal plane.
    so = wp.where(wp.randi(rng) % 4 == 0, wp.where(wp.randf(rng) < 0.5, -1.0, 1.0), wp.randf(rng, -1.0, 1.0))
    wo = wp.vec3(so, 0.0, wp.sqrt(wp.max(0.0, 1.0 - so * so)))
    wi = wp.normalize(wp.vec3(wp.randf(rng, -1.0, 1.0), wp.randf(rng, -1.0, 1.0), wp.randf(rng, -1.0, 1.0)) + wp.vec3(1.0e-6))
    f = hair_bsdf_eval(b, wo, wi)
    p = hair_bsdf_pdf(b, wo, wi)
    s = hair_bsdf_sample(b, wo, wp.randf(rng), wp.vec2(wp.randf(rng), wp.randf(rng)))
    ok = wp.isfinite(f) and wp.isfinite(p) and wp.isfinite(s.f) and wp.isfinite(s.pdf) and wp.isfinite(s.wi)
    ok = ok and p >= 0.0 and s.pdf >= 0.0 and wp.min(wp.min(f[0], f[1]), f[2]) >= 0.0
    ok = ok and wp.abs(wp.length(s.wi) - 1.0) < 1.0e-3
    if not ok:
        wp.atomic_add(bad, 0, 1)


def stress_hair(total: int, seed: int, device: str) -> dict:
    bad, done = wp.zeros(1, dtype=wp.int32, device=device), 0
    while done < total:
        k = min(total - done, 1_000_000)
        wp.launch(hair_extremes_kernel, k, device=device, inputs=[seed + done, bad])
        done += k
    return {"queries": total, "bad_results": int(bad.numpy()[0])}


def stress_tables(total: int, seed: int, device: str) -> dict:
    """Iso lookups for grazing, normal and below-horizon views, roughness below, at and above
    its clamps: every returned M^-1 must be finite and invertible, magnitudes finite."""
    from warp_ltc.tables import load_iso_table, lookup_iso

    rng = np.random.default_rng(seed)
    tab = load_iso_table(device)
    ct = np.concatenate([rng.uniform(-0.2, 1.0, total - 4), [0.0, 1.0, 1e-7, -1.0]])
    st = np.sqrt(np.maximum(0.0, 1 - ct * ct))
    wo = np.stack([st, np.zeros_like(st), ct], 1).astype(np.float32)
    alpha = np.concatenate([10 ** rng.uniform(-7, 0.3, total - 4), [0.0, 1e-4, 1.0, 2.0]]).astype(np.float32)
    minv, mag, fres = lookup_iso(tab, wo, alpha, device)
    det = np.linalg.det(np.asarray(minv, np.float64))
    finite = np.isfinite(minv).all((1, 2)) & np.isfinite(mag) & np.isfinite(fres)
    return {"queries": total, "non_finite": int((~finite).sum()), "singular": int((np.abs(det) < 1e-12).sum())}


def stress_ltc_ratio(total: int, seed: int, device: str) -> dict:
    """warp_ltc.ltc_ratio through benchmarks.ltc_tables.ratio_kernel: random LTC matrices (a third
    near-singular), quads from tiny to huge, squeezed against the horizon or straddling it, views
    down to grazing, alphas below and above their clamps, zero magnitudes. Counts non-finite
    results and factors outside [0, RATIO_MAX]."""
    from warp_ltc.ltc_ratio import RATIO_MAX

    from .ltc_tables import ltc_ratio_energy
    from .stress import polygon_batch, random_minv

    rng = np.random.default_rng(seed)
    minv = random_minv(rng, total).astype(np.float32)
    quad = lambda b: b[:, :4] if b.shape[1] >= 4 else np.concatenate([b, b[:, -1:]], 1)  # noqa: E731
    poly = np.concatenate([quad(polygon_batch(rng, total // 4 + 1)) for _ in range(4)])[:total]
    ct = np.concatenate([rng.uniform(0.0, 1.0, total - 3), [0.0, 1e-7, 1.0]])
    phi = rng.uniform(0, 2 * np.pi, total)
    st = np.sqrt(np.maximum(0.0, 1 - ct * ct))
    wo = np.stack([st * np.cos(phi), st * np.sin(phi), ct], 1)
    ax, ay = (10 ** rng.uniform(-7, 0.3, total) for _ in range(2))
    mag = np.where(rng.random(total) < 0.05, 0.0, rng.uniform(0, 1, total))
    r = ltc_ratio_energy(minv, wo, ax, ay, mag, poly)
    ok = np.isfinite(r).all(1)
    k = r[ok, 3]
    return {"queries": total, "non_finite": int((~ok).sum()), "factor_out_of_range": int(((k < 0) | (k > RATIO_MAX)).sum()),
            "corrected": int((k != 1.0).sum())}


def stress_scenes(device: str) -> dict:
    """Relative change of the default scene's mean radiance when scaled or translated."""
    import usd_scenes
    from usd_scenes.render import RenderOptions, render_with_stats
    from usd_scenes.scene import transformed

    scene = usd_scenes.load(usd_scenes.default_scene_path())
    opts = RenderOptions(spp=16, max_depth=2, device=device, resolution=(160, 90), seed=3)
    ref, _ = render_with_stats(scene, "pt", opts)
    out = {}
    for name, s, o in [("scale_1e-3", 1e-3, 0.0), ("scale_1e3", 1e3, 0.0), ("translate_1e4", 1.0, 1e4)]:
        img, st = render_with_stats(transformed(scene, s, (o, o, o)), "pt", opts)
        out[name] = {"relative_mean_change": float(abs(img.mean() - ref.mean()) / ref.mean()),
                     "pixels_within_5pct": float(np.isclose(img, ref, rtol=0.05, atol=0.01 * ref.max()).mean()),
                     "rejected_samples": st["rejected_samples"], "non_finite": int((~np.isfinite(img)).sum())}
    return out


def stress_visibility(total: int, seed: int, device: str) -> dict:
    """Random light/occluder configurations (many grazing, touching, nested or straddling the
    light's plane) with random LTC matrices: NaN/Inf and negative counts, the results that
    exceed the unshadowed integral, and how often each fallback flag fires."""
    from .stress import random_minv
    from .visibility_cases import evaluate, random_config, spread

    rng = np.random.default_rng(seed)
    bad = over = n = 0
    excess = 0.0
    flags = np.zeros(32, np.int64)
    while n < total:
        k = min(total - n, 5000)
        configs = spread([random_config(rng) for _ in range(k)])
        r = evaluate(configs, minv=random_minv(rng, k), device=device)
        e, u = r["e"], r["unshadowed"]
        bad += int((~np.isfinite(e)).any(1).sum() + (e < 0).any(1).sum())
        ok = r["flags"] == 0
        # Visible part above the whole light: beyond float32 rounding of the two routes to the
        # same integral (pieces vs the light itself), which near-singular M^-1 amplifies.
        over += int((e[ok] > u[ok] * (1 + 1e-5) + 1e-7).any(1).sum())
        excess = max(excess, float(np.max((e[ok] - u[ok]) / np.maximum(u[ok], 1e-2), initial=0.0)))
        flags += np.bincount(r["flags"], minlength=32)[:32]
        n += k
    return {"configurations": total, "nan_inf_or_negative": bad, "visible_exceeds_unshadowed": over,
            "max_excess_over_unshadowed": excess,
            "flag_counts": {int(i): int(c) for i, c in enumerate(flags) if c}}
