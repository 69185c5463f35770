"""The hair furnace on any device: sigma_a = 0 fibres on a white head under a dome of radiance 1
(usd_scenes/data/hair_furnace.usda, fibres 4x thicker as in tests/test_hair_pt.py), so every
pixel converges to 1. Reports the hair pixels' mean, its standard error and the non-finite
pixels: the accuracy check for kernel builds the CPU tests cannot see (CUDA, fast_math).

    python -m benchmarks.hair_furnace --device cuda:0 --resolution 256 192 --spp 64
"""
from __future__ import annotations

import argparse

import numpy as np

from usd_scenes.render import RenderOptions, render_with_stats
from warp_hair.bundled_scenes import load_bundled
from warp_hair.pathtrace import hair_pixel_mean
from warp_ltc import occupancy

from .common import provenance, save


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--resolution", type=int, nargs=2, default=(64, 48))
    ap.add_argument("--spp", type=int, default=32)
    ap.add_argument("--tag", default="")
    args = ap.parse_args()
    scene = load_bundled("hair_furnace", 4.0)
    img, st = render_with_stats(scene, "hair-pt", RenderOptions(spp=args.spp, device=args.device,
                                                               resolution=tuple(args.resolution)))
    mean, se, n = hair_pixel_mean(img, st)
    rec = {**provenance(args.device), "kernel_options": occupancy.kernel_options("hair_pt"),
           "resolution": list(args.resolution), "spp": args.spp, "hair_pixels": n,
           "hair_mean": mean, "hair_standard_error": se, "image_mean": float(img.mean()),
           "non_finite_pixels": int((~np.isfinite(img)).any(-1).sum()), "rr_kills": st["rr_kills"]}
    print(f"hair furnace on {args.device}: hair pixels {rec['hair_mean']:.5f} +- {se:.5f} ({rec['hair_pixels']} px), "
          f"image {rec['image_mean']:.5f}, non-finite {rec['non_finite_pixels']}", flush=True)
    save(f"hair_furnace_{args.device.replace(':', '')}{'_' + args.tag if args.tag else ''}", rec)


if __name__ == "__main__":
    main()
