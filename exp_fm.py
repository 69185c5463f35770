"""Session 28 diagnostic (not shipped): where fast_math's extra polygon errors fall."""
import sys
import numpy as np
import warp as wp
from benchmarks import stress
from benchmarks.stress import ltc_polygon, polygon_batch, random_minv, scaled_error

dev = sys.argv[1]
fm = sys.argv[2] == "fast"
wp.set_module_options({"fast_math": fm}, stress)
rng = np.random.default_rng(7)
rows = []
for _ in range(10):
    k = 100_000
    v, m = polygon_batch(rng, k), random_minv(rng, k).astype(np.float32)
    e = scaled_error(ltc_polygon(v, m, np.float32, dev), ltc_polygon(v, m, np.float64, dev))
    cond = np.linalg.cond(m.astype(np.float64))
    scale = np.abs(v).max((1, 2))
    graz = np.abs(v[..., 2]).max(1) < 1e-3 * scale
    rows.append(np.stack([e, cond, scale, graz], 1))
r = np.concatenate(rows)
e, cond, scale, graz = r.T
print("fast_math" if fm else "base", "queries", len(e), "over 0.1:", int((e > 0.1).sum()), "max %.3g" % e.max())
for cn, c in (("cond<10", cond < 10), ("cond 10-1e3", (cond >= 10) & (cond < 1e3)), ("cond>=1e3", cond >= 1e3)):
    for sn, s in (("scale<1e-2", scale < 1e-2), ("scale 1e-2..1e2", (scale >= 1e-2) & (scale < 1e2)), ("scale>=1e2", scale >= 1e2)):
        sel = c & s
        print(f"  {cn:12s} {sn:16s} n={int(sel.sum()):7d} over0.1={int((e[sel] > 0.1).sum()):4d} "
              f"p99.9={np.quantile(e[sel], 0.999) if sel.any() else 0:.2e} grazing_over0.1={int((e[sel & (graz > 0)] > 0.1).sum())}")
