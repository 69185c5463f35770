"""Numerical stress tests: NaN/Inf counts and worst-case errors far outside normal use.

    python -m benchmarks.stress                  # 1e7 polygon queries, all sections
    python -m benchmarks.stress --quick          # 1e5, what tests/test_stress.py runs
    python -m benchmarks.stress --sections polygons visibility   # some sections only

Sections: LTC polygon integration in float32 against the float64 instantiation of the same
generic Warp code, and both against an independent float64 formula (grazing views,
polygons touching or crossing the horizon, tiny and huge polygons, near-singular matrices);
LTC table lookups at and beyond their clamps; the ltc_ratio correction on degenerate lights,
matrices, views and alphas; analytic visibility on random and degenerate
occluder configurations; the hair BSDF at extreme h, theta and beta; scene scale and offset
invariance of the reference PT.
"""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np
import warp as wp

from warp_ltc.polygon import ltc_evaluate, polygon_add, polygon_empty

from .common import provenance, save
from .polygon64 import form_factor_ref, random_polygons

SECTIONS = ("polygons", "hair_bsdf", "ltc_tables", "ltc_ratio", "visibility", "scenes")
FF_FLOOR = 1e-2  # errors are relative above this integral value and absolute below (see test_polygon)


@wp.kernel
def ltc_polygon_kernel(verts: wp.array3d(dtype=Any), minv: wp.array(dtype=Any), out: wp.array(dtype=Any)):
    """Generic: the float32 overload is what the renderer runs, the float64 one its ground truth."""
    i = wp.tid()
    m = minv[i]
    p = polygon_empty(m[0])
    for k in range(verts.shape[1]):
        p = polygon_add(p, type(m[0])(verts[i, k, 0], verts[i, k, 1], verts[i, k, 2]))
    out[i] = ltc_evaluate(m, p)


for _t, _m in ((wp.float32, wp.mat33), (wp.float64, wp.mat33d)):
    wp.overload(ltc_polygon_kernel, [wp.array3d(dtype=_t), wp.array(dtype=_m), wp.array(dtype=_t)])


def ltc_polygon(v: np.ndarray, m: np.ndarray, dtype, device: str) -> np.ndarray:
    """ltc_evaluate of polygons v (B, n, 3) under matrices m (B, 3, 3) in float32 or float64."""
    mat = wp.mat33 if dtype == np.float32 else wp.mat33d
    out = wp.zeros(len(v), dtype=wp.float32 if dtype == np.float32 else wp.float64, device=device)
    wp.launch(ltc_polygon_kernel, len(v), device=device, inputs=[
        wp.array(v.astype(dtype), device=device), wp.array(m.astype(dtype), dtype=mat, device=device), out])
    return out.numpy().astype(np.float64)


def random_minv(rng, count: int) -> np.ndarray:
    """A third identity (Lambert), a third LTC-like (upper-triangular-ish, anisotropic), a third
    near-singular (one singular value down to 1e-4), all with positive determinant."""
    m = np.tile(np.eye(3), (count, 1, 1))
    k = rng.integers(0, 3, count)
    ltc = np.eye(3) + rng.normal(scale=0.6, size=(count, 3, 3)) * np.array([[1, 0.3, 1], [0.3, 1, 0.3], [1, 0.3, 0.2]])
    u, _, vt = np.linalg.svd(rng.normal(size=(count, 3, 3)))
    s = np.stack([np.ones(count), 10 ** rng.uniform(-2, 0, count), 10 ** rng.uniform(-4, -2, count)], 1)
    sing = u @ (s[:, :, None] * vt)
    m[k == 1], m[k == 2] = ltc[k == 1], sing[k == 2]
    det = np.linalg.det(m)
    m[det < 0] *= -1.0  # det(-M) = -det(M) in 3D
    return m


def polygon_batch(rng, count: int) -> np.ndarray:
    n = int(rng.integers(3, 9))
    kind = ["convex", "star", "cone"][int(rng.integers(0, 3))]
    v = random_polygons(rng, count, n, kind, touch=0.3, dtype=np.float64)
    scale = 10 ** rng.uniform(-4, 4, (count, 1, 1))  # tiny to huge, and far away
    grazing = rng.random(count) < 0.3
    v[grazing, :, 2] *= 1e-3  # polygons squeezed against the horizon: grazing directions
    return (v * scale).astype(np.float32)


def scaled_error(got, ref):
    return np.abs(got - ref) / np.maximum(np.abs(ref), FF_FLOOR)


def error_summary(e: np.ndarray) -> dict:
    return {"max_scaled_error": float(e.max()), "p99_9_scaled_error": float(np.quantile(e, 0.999)),
            "p99_scaled_error": float(np.quantile(e, 0.99)), "count_error_over_0.1": int((e > 0.1).sum())}


def stress_polygons(total: int, batch: int, seed: int, device: str, independent: int = 1_000_000) -> dict:
    """float32 ltc_evaluate against the float64 instantiation of the same code on the same
    (float32) inputs; and, as a check on the code itself, both against the independent float64
    formula of benchmarks.polygon64 on the first `independent` queries (numpy, the slow part)."""
    rng = np.random.default_rng(seed)
    e_same, e_ind, e_64, bad, done = [], [], [], 0, 0
    while done < total:
        k = min(batch, total - done)
        v, m = polygon_batch(rng, k), random_minv(rng, k).astype(np.float32)
        got = ltc_polygon(v, m, np.float32, device)
        same = ltc_polygon(v, m, np.float64, device)
        bad += int((~np.isfinite(got)).sum()) + int((~np.isfinite(same)).sum())
        ok = np.isfinite(got) & np.isfinite(same)
        e_same.append(scaled_error(got[ok], same[ok]))
        j = max(min(k, independent - done), 0)
        if j > 0:
            ind = form_factor_ref(np.einsum("bij,bnj->bni", m[:j].astype(np.float64), v[:j].astype(np.float64)))
            okj = ok[:j]
            e_ind.append(scaled_error(got[:j][okj], ind[okj]))
            e_64.append(scaled_error(same[:j][okj], ind[okj]))
        done += k
    # Errors near 1 are whole-hemisphere flips: a transformed edge passing within float32
    # rounding of the shading point (nearly antipodal vertices) has an ill-defined arc.
    return {"queries": total, "nan_or_inf": bad, "error_floor": FF_FLOOR,
            **error_summary(np.concatenate(e_same)),
            "independent_queries": min(independent, total),
            "vs_independent_formula": error_summary(np.concatenate(e_ind)),
            "float64_kernel_vs_independent_formula": error_summary(np.concatenate(e_64))}


def fast_math_everywhere() -> None:
    """CUDA fast_math for the kernels of every section (the CPU ignores it): the modules they
    launch from, imported here so that the option is set before they compile."""
    from warp._src.context import user_modules

    from . import ltc_tables, stress_more, visibility_cases  # noqa: F401
    from warp_ltc import tables  # noqa: F401

    for name, module in list(user_modules.items()):
        if name == "__main__" or name.startswith(("benchmarks.", "warp_ltc.", "warp_hair.", "usd_scenes.")):
            wp.set_module_options({"fast_math": True}, module)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--device", default=None)
    ap.add_argument("--queries", type=int, default=10_000_000)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--sections", nargs="+", choices=SECTIONS, default=None,
                    help="run only these (default: all; --quick leaves out scenes)")
    ap.add_argument("--fast-math", action="store_true",
                    help="compile every kernel here with CUDA fast_math (as hair_pt ships; ltc: RESULTS.md session 28)")
    args = ap.parse_args(argv)
    device = str(wp.get_device(args.device))
    if args.fast_math:
        fast_math_everywhere()
    n = 100_000 if args.quick else args.queries
    from .stress_more import stress_hair, stress_ltc_ratio, stress_scenes, stress_tables, stress_visibility

    runs = {"polygons": lambda: stress_polygons(n, min(n, 1_000_000), args.seed, device),
            "hair_bsdf": lambda: stress_hair(n, args.seed, device),
            "ltc_tables": lambda: stress_tables(min(n, 1_000_000), args.seed, device),
            "ltc_ratio": lambda: stress_ltc_ratio(min(n, 1_000_000), args.seed, device),
            "visibility": lambda: stress_visibility(min(n // 20, 100_000), args.seed, device),
            "scenes": lambda: stress_scenes(device)}
    sections = args.sections or [k for k in runs if not (args.quick and k == "scenes")]
    report = provenance(device)
    for k in sections:
        report[k] = runs[k]()
        print(k, report[k], flush=True)
    report["fast_math"] = bool(args.fast_math)
    if not args.quick:
        tag = ("" if args.sections is None else "_" + "_".join(sections)) + ("_fast_math" if args.fast_math else "")
        save(f"stress_{device.replace(':', '')}{tag}", report)
    return report


if __name__ == "__main__":
    main()
