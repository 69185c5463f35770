"""How much of ltc-shadow's error on a GGX scene is the GGX LTC and how much the shadows: the
equal-time comparison of benchmarks.ltc_shadow on the scene as it is and with every material's
F0 set to 0 (Lambert receivers; the same geometry, lights and occluders).

    python -m benchmarks.ltc_shadow_ggx_share [--scene default.usda] [--resolution 64 36]
"""

from __future__ import annotations

import argparse
import copy

import numpy as np
import warp as wp

import usd_scenes
from usd_scenes.device import upload
from usd_scenes.render import RenderOptions, render_with_stats

from .common import provenance, save
from .metrics import mse


def compare(scene, res, ref_spp: int, spp: int, reps: int) -> dict:
    ds = upload(scene, "cpu")
    opts = lambda n, seed=1: RenderOptions(spp=n, seed=seed, max_depth=1, device="cpu", resolution=res)  # noqa: E731
    ref, _ = render_with_stats(scene, "pt", opts(ref_spp), ds)
    render_with_stats(scene, "ltc-shadow", opts(spp), ds)  # compile
    times = []
    for _ in range(reps):
        img, st = render_with_stats(scene, "ltc-shadow", opts(spp), ds)
        times.append(st["stages"]["shade_visibility"])
    t = float(np.median(times))
    pt64, pst = render_with_stats(scene, "pt", opts(64, 3), ds)
    pt_spp = max(1, int(t / (pst["stages"]["path_trace"] / 64)))
    pt, _ = render_with_stats(scene, "pt", opts(pt_spp, 9), ds)
    noise = mse(pt64, ref) * 64 / ref_spp  # the reference's own noise, from the PT's at 64 spp
    return {"ltc_shadow_seconds": t, "ltc_shadow_mse": mse(img, ref), "pt_spp": pt_spp, "pt_mse": mse(pt, ref),
            "ref_noise_mse": noise, "ratio": mse(pt, ref) / mse(img, ref),
            "ratio_noise_corrected": (mse(pt, ref) - noise) / max(mse(img, ref) - noise, 1e-30)}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scene", default="default.usda")
    ap.add_argument("--resolution", type=int, nargs=2, default=(64, 36))
    ap.add_argument("--ref-spp", type=int, default=16384)
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--reps", type=int, default=5)
    args = ap.parse_args()
    wp.config.quiet = True
    base = usd_scenes.load(usd_scenes.default_scene_path().replace("default.usda", args.scene))
    rec = {**provenance("cpu"), "scene": args.scene, "resolution": list(args.resolution), "ref_spp": args.ref_spp,
           "spp": args.spp, "rows": {}}
    for label in ("as_is", "f0_zero"):
        scene = copy.deepcopy(base)
        if label == "f0_zero":
            for m in scene.materials:
                m.f0 = (0.0, 0.0, 0.0)
        r = compare(scene, tuple(args.resolution), args.ref_spp, args.spp, args.reps)
        rec["rows"][label] = r
        print(f"{label:8s} ltc-shadow {r['ltc_shadow_seconds'] * 1e3:.1f} ms MSE {r['ltc_shadow_mse']:.3e} | PT "
              f"{r['pt_spp']} spp MSE {r['pt_mse']:.3e} | ratio {r['ratio']:.1f} (less the reference's noise "
              f"{r['ref_noise_mse']:.1e}: {r['ratio_noise_corrected']:.1f})", flush=True)
    print("wrote", save("ltc_shadow_ggx_share_cpu", rec))


if __name__ == "__main__":
    main()
