"""Peer methods for the harness: `mitsuba-direct` and `mitsuba-path`, registered only when
Mitsuba imports (`pip install warp-pbr[peers]`); otherwise one message and no peer rows.

A peer method has our signature fn(scene, dscene, opts) and ignores dscene. The Mitsuba scene
is built once per (scene, resolution) and reused, as our DeviceScene is, so timings cover
rendering only; the first call also pays Mitsuba's LLVM JIT compile (the harness's warm-up).
A scene the converter cannot map renders as NaN with the reason in stats["skipped"].
"""

from __future__ import annotations

import sys
import time
import warnings

import numpy as np

from usd_scenes.render import RenderOptions, image_size, register

from . import import_mitsuba

try:
    mi = import_mitsuba()
except ImportError as e:
    mi = None
    print(f"benchmarks.peers: Mitsuba 3 unavailable, peer methods skipped ({e})", file=sys.stderr)

_cache: dict = {}


def _mitsuba_scene(scene, w: int, h: int):
    from . import mitsuba as pm

    key = (id(scene), w, h)
    if key not in _cache:
        t0 = time.perf_counter()
        try:
            _cache[key] = (mi.load_dict(pm.convert(scene, w, h)), None, time.perf_counter() - t0)
        except pm.Unmappable as e:
            warnings.warn(f"{scene.source}: Mitsuba peer skipped: {e}", stacklevel=3)
            _cache[key] = (None, str(e), 0.0)
    return _cache[key]


def _render_here(scene, w: int, h: int, spp: int, seed: int, max_depth: int):
    """(image or None, timings / the skip reason) in this process, the scene converted once."""
    from . import mitsuba as pm

    s, why, convert_s = _mitsuba_scene(scene, w, h)
    if s is None:
        return None, {"skipped": why}
    t0 = time.perf_counter()
    img = pm.render(s, spp, seed, mi.load_dict(pm.integrator(max_depth)))
    return img, {"convert": convert_s, "render": time.perf_counter() - t0, "variant": mi.variant()}


def _render(scene, opts: RenderOptions, max_depth: int):
    w, h = image_size(scene, opts)
    isolate = bool(opts.extra.get("isolate"))
    if isolate:  # a process of its own (isolated.py)
        from .isolated import render_isolated as how
    else:
        how = _render_here
    img, t = how(scene, w, h, opts.spp, opts.seed, max_depth)
    if img is None:
        return np.full((h, w, 3), np.nan, np.float32), {"stages": {}, "skipped": {"mitsuba": t["skipped"]}}
    return img, {"stages": {"convert": t["convert"], "render": t["render"]}, "skipped": {}, "variant": t["variant"],
                 "seconds": t["render"], "isolated": isolate}


if mi is not None:

    @register("mitsuba-direct", "Mitsuba 3 path tracer at direct lighting (its max_depth 2 = our 1)", curves=True)
    def mitsuba_direct(scene, dscene, opts: RenderOptions):
        return _render(scene, opts, 1)

    @register("mitsuba-path", "Mitsuba 3 path tracer at our depth (its max_depth = ours + 1); hair-pt's on hair",
              curves=True)
    def mitsuba_path(scene, dscene, opts: RenderOptions):
        from warp_hair.methods import hair_depth

        # Hair scenes are compared with hair-pt, which traces at least 100 bounces.
        return _render(scene, opts, hair_depth(opts) if scene.curves else opts.max_depth)

    # Their error falls with spp: let the harness sweep budgets for them as for `pt`.
    # benchmarks.run is `__main__` under `python -m benchmarks.run`.
    for _mod in (sys.modules.get("benchmarks.run"), sys.modules.get("__main__")):
        if isinstance(getattr(_mod, "STOCHASTIC", None), set):
            _mod.STOCHASTIC.update({"mitsuba-direct", "mitsuba-path"})
