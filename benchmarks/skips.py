"""What "skip what the scene doesn't need" saves, on scenes built to exercise each skip.

    python -m benchmarks.skips --device cuda:0

Each row renders the same image twice: once as the renderer does (the skip on) and once
with the skip defeated, and reports both times (medians after a warm-up) and the saving.
- visibility: ltc-shadow on unoccluded.usda, where no occluder can reach a light, against
  the same render with occluder culling off (every part is tested).
- aniso table: an all-isotropic scene through the isotropic kernel against the anisotropic
  kernel (which also reads the 4D table).
- hair kernels: a mesh scene never loads warp_hair's kernels; the saving is their compile time
  from a cold kernel cache, measured in a subprocess.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time

import numpy as np
import warp as wp

import usd_scenes
from usd_scenes.device import upload
from usd_scenes.render import METHODS, RenderOptions, _load_methods

from .common import provenance, save
from .run import time_method

DATA = usd_scenes.default_scene_path().replace("default.usda", "")


def timed(method, scene, dscene, opts, reps):
    img, stats, med, _, _ = time_method(METHODS[method].fn, scene, dscene, opts, reps)
    return img, stats, med


def visibility_skip(device, res, reps):
    scene = usd_scenes.load(DATA + "unoccluded.usda")
    dscene = upload(scene, device)
    on = timed("ltc-shadow", scene, dscene, RenderOptions(spp=1, device=device, resolution=res, max_depth=1), reps)
    off = timed("ltc-shadow", scene, dscene, RenderOptions(spp=1, device=device, resolution=res, max_depth=1, extra={"cull": False}), reps)
    return {"skip": "visibility (no occluder reaches a light)", "scene": "unoccluded.usda", "on_seconds": on[2],
            "off_seconds": off[2], "same_image": bool(np.allclose(on[0], off[0], rtol=1e-4, atol=1e-6)),
            "skipped_pairs": on[1].get("skipped", {}).get("visibility", "")}


def aniso_skip(device, res, reps):
    scene = usd_scenes.load(DATA + "unoccluded.usda")  # isotropic metal floor
    dscene = upload(scene, device)
    opts = RenderOptions(spp=1, device=device, resolution=res, max_depth=1)
    on = timed("ltc", scene, dscene, opts, reps)
    dscene.has_aniso = True  # defeat the skip: the 4D-table kernel for the same materials
    off = timed("ltc", scene, dscene, opts, reps)
    return {"skip": "anisotropic table (all materials isotropic)", "scene": "unoccluded.usda", "on_seconds": on[2],
            "off_seconds": off[2], "same_image": bool(np.allclose(on[0], off[0], rtol=2e-2, atol=1e-4))}


def hair_skip(device):
    """Cold compile time of the hair kernels, which a mesh scene never pays."""
    code = ("import time, warp as wp; wp.config.log_level = wp.LOG_WARNING; wp.init();"
            "import warp_hair.pathtrace as m; t = time.perf_counter();"
            f"wp.load_module(m, device='{device}'); print(time.perf_counter() - t)")
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "WARP_CACHE_PATH": cache}
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    compile_s = float(out.stdout.strip().splitlines()[-1])
    _load_methods()
    scene = usd_scenes.load(DATA + "lambert_rect.usda")
    t0 = time.perf_counter()
    METHODS["pt"].fn(scene, upload(scene, device), RenderOptions(spp=1, device=device, resolution=(16, 16)))
    loaded = "warp_hair.pathtrace" in sys.modules
    return {"skip": "hair kernels (no curves)", "scene": "lambert_rect.usda", "on_seconds": time.perf_counter() - t0,
            "saved_compile_seconds": compile_s, "hair_module_loaded_by_pt": loaded}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--device", default=None)
    ap.add_argument("--resolution", type=int, nargs=2, default=None, help="default 1920 1080 on CUDA, 96 54 on CPU")
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--no-hair", action="store_true", help="skip the cold-compile measurement (slow on CPU)")
    args = ap.parse_args(argv)
    wp.config.log_level = wp.LOG_WARNING
    _load_methods()
    device = str(wp.get_device(args.device))
    res = tuple(args.resolution or ((1920, 1080) if device.startswith("cuda") else (96, 54)))
    rows = [visibility_skip(device, res, args.reps), aniso_skip(device, res, args.reps)]
    if not args.no_hair:
        rows.append(hair_skip(device))
    for r in rows:
        print(r)
    print("wrote", save(f"skips_{device.replace(':', '')}", {**provenance(device), "resolution": list(res), "rows": rows}))
    return rows


if __name__ == "__main__":
    main()
