"""What `--method auto` sees on hair: the probe's share of rays beyond beta, per scene and beta.

    python -m benchmarks.hair_auto_probe --device cpu

The probe is warp_hair.methods.auto_hair's own (probe_options: a 1-spp hair-pt frame,
AUTO_PROBE_PIXELS on its longer side); hair-neural runs where the share is AUTO_NEURAL_SHARE or more. The
threshold comes from the hair_neural benchmark's equal-error speed-ups (RESULTS.md).
"""

from __future__ import annotations

import argparse
import time

import warp as wp

import usd_scenes
from usd_scenes.device import upload
from usd_scenes.render import RenderOptions
from warp_hair import methods

from .common import provenance, save

SCENES = ("hair_small", "hair_curly", "hair_dense", "hair_dense_curly")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--device", default=None)
    p.add_argument("--scenes", nargs="+", default=list(SCENES))
    p.add_argument("--betas", nargs="+", type=int, default=[1, 5, 13])
    args = p.parse_args(argv)
    device = str(wp.get_device(args.device))
    data = usd_scenes.default_scene_path().replace("default.usda", "")
    rec = {**provenance(device), "threshold": methods.AUTO_NEURAL_SHARE, "scenes": {}}
    for name in args.scenes:
        scene = usd_scenes.load(f"{data}{name}.usda")
        dscene = upload(scene, device)
        opts = methods.probe_options(scene, RenderOptions(device=device))
        methods.render_hair_pt_method(scene, dscene, opts)  # builds the fibre tree, compiles
        t0 = time.perf_counter()
        _, st = methods.render_hair_pt_method(scene, dscene, opts)
        secs = time.perf_counter() - t0
        shares = {b: methods.rays_beyond(st["path_length_histogram"], b) for b in args.betas}
        rec["scenes"][name] = {"probe_seconds": secs, "resolution": list(opts.resolution), "rays_beyond": shares,
                               "mean_path_length": st["mean_path_length"]}
        picks = ", ".join(f"beta {b}: {v:.1%} -> {'hair-neural' if v >= methods.AUTO_NEURAL_SHARE else 'hair-pt'}"
                          for b, v in shares.items())
        print(f"{name}: probe {secs * 1e3:.1f} ms at {opts.resolution[0]}x{opts.resolution[1]}; {picks}", flush=True)
    print(save(f"hair_auto_probe_{device.replace(':', '')}", rec))


if __name__ == "__main__":
    main()
