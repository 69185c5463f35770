"""The hair furnace on any device: sigma_a = 0 fibres on a white head under a dome of radiance 1
(usd_scenes/data/hair_furnace.usda, fibres 4x thicker as in tests/test_hair_pt.py), so every
pixel converges to 1. Reports the hair pixels' mean, its standard error and the non-finite
pixels: the accuracy check for kernel builds the CPU tests cannot see (CUDA, fast_math).

    python -m benchmarks.hair_furnace --device cuda:0 --resolution 256 192 --spp 64
"""
from __future__ import annotations

import argparse

import numpy as np

import usd_scenes
from usd_scenes.render import RenderOptions, render_with_stats
from warp_ltc import occupancy

from .common import provenance, save


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--resolution", type=int, nargs=2, default=(64, 48))
    ap.add_argument("--spp", type=int, default=32)
    ap.add_argument("--tag", default="")
    args = ap.parse_args()
    scene = usd_scenes.load(usd_scenes.default_scene_path().rsplit("/", 1)[0] + "/hair_furnace.usda")
    for c in scene.curves:
        c.widths = (c.widths * 4.0).astype(np.float32)
    img, st = render_with_stats(scene, "hair-pt", RenderOptions(spp=args.spp, device=args.device,
                                                               resolution=tuple(args.resolution)))
    hair = st["_hair_coverage"] > 0.5
    se = float(np.sqrt(st["_variance_of_mean"][hair, 1].sum()) / max(hair.sum(), 1))
    rec = {**provenance(args.device), "kernel_options": occupancy.kernel_options("hair_pt"),
           "resolution": list(args.resolution), "spp": args.spp, "hair_pixels": int(hair.sum()),
           "hair_mean": float(img[hair, 1].mean()), "hair_standard_error": se, "image_mean": float(img.mean()),
           "non_finite_pixels": int((~np.isfinite(img)).any(-1).sum()), "rr_kills": st["rr_kills"]}
    print(f"hair furnace on {args.device}: hair pixels {rec['hair_mean']:.5f} +- {se:.5f} ({rec['hair_pixels']} px), "
          f"image {rec['image_mean']:.5f}, non-finite {rec['non_finite_pixels']}", flush=True)
    save(f"hair_furnace_{args.device.replace(':', '')}{'_' + args.tag if args.tag else ''}", rec)


if __name__ == "__main__":
    main()
