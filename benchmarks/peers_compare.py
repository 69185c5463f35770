"""Side by side with Mitsuba 3 on this machine, in one run (writes results/peers_<device>.json).

    python -m benchmarks.peers_compare                 # CPU: equal spp + time to equal error
    python -m benchmarks.peers_compare --threads 1     # Mitsuba on one thread, as Warp's CPU

1. Equal spp: our `pt` against `mitsuba-path`, same scene, resolution, spp and depth.
2. Time to equal error: `ltc` (and `ltc-shadow` on shadow_box) against Mitsuba's spp sweep on
   Lambert scenes, where the LTC is exact, Mitsuba's BSDF equals ours and both converge to the
   same reference (our cached PT). Ours run at 1 and 16 camera rays per pixel (the latter with
   edge refinement) and at 1 ray with neighbour edge detection (16 x 16 on the edges, ray by
   ray or multisampled; OURS);
   the summary takes the fastest that reaches Mitsuba's largest budget's
   error, else the most accurate. GGX scenes are left out of (2): Mitsuba's separable Smith G
   makes it converge elsewhere.
Times are medians of --reps after a warm-up (compilation) run, for both renderers.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

import usd_scenes
from usd_scenes.device import upload
from usd_scenes.render import METHODS, RenderOptions, _load_methods

from .common import provenance, save
from .metrics import all_errors
from .references import reference

DATA = Path(usd_scenes.default_scene_path()).parent
EQUAL_SPP = [("lambert_rect.usda", 1), ("shadow_box.usda", 1), ("default.usda", 1), ("default.usda", 4)]
EQUAL_ERROR = {"lambert_rect.usda": "ltc", "lambert_disk.usda": "ltc", "lambert_sphere.usda": "ltc",
               "shadow_box.usda": "ltc-shadow"}
# Ours: (camera rays per pixel, extra options): 1 ray, a 4 x 4 grid with edge refinement, and
# 1 ray whose edges are found against the neighbours' rays and shaded with 16 x 16 rays, ray by
# ray or multisampled (each surface in an edge pixel shaded once a quadrant); multisampled also
# with 10 x 10 and 32 x 32 rays.
NB = {"edge_neighbours": True}
OURS = [(1, {}), (16, {}), (1, {**NB, "edge_refine": 16})] + [
    (1, {**NB, "edge_refine": r, "edge_msaa": True}) for r in (10, 16, 32)]


def timed(name: str, scene, dscene, opts: RenderOptions, reps: int):
    import warp as wp

    fn = METHODS[name].fn
    fn(scene, dscene, opts)  # warm-up: Warp module load / Mitsuba JIT
    times, img = [], None
    for r in range(reps):
        opts.seed = 100 + r
        t0 = time.perf_counter()
        img, _ = fn(scene, dscene, opts)
        wp.synchronize_device(dscene.device)
        times.append(time.perf_counter() - t0)
    return img, float(np.median(times))


def equal_spp(args) -> list[dict]:
    rows = []
    for file, depth in EQUAL_SPP:
        scene = usd_scenes.load(str(DATA / file))
        dscene = upload(scene, "cpu")
        for name in ("pt", "mitsuba-path"):
            opts = RenderOptions(spp=args.spp, max_depth=depth, device="cpu", resolution=tuple(args.resolution))
            _, t = timed(name, scene, dscene, opts, args.reps)
            rows.append({"scene": file, "method": name, "max_depth": depth, "spp": args.spp, "seconds": t})
            print(f"equal spp  {file:18s} depth {depth} {name:13s} {t * 1e3:9.1f} ms", flush=True)
    return rows


def equal_error(args) -> list[dict]:
    rows = []
    res = tuple(args.resolution)
    for file, ours in EQUAL_ERROR.items():
        path = str(DATA / file)
        ref, _ = reference(path, res, args.ref_spp, 1, "cpu")
        scene = usd_scenes.load(path)
        dscene = upload(scene, "cpu")
        for name, budgets in ((ours, OURS), ("mitsuba-direct", [(s, {}) for s in args.sweep])):
            for spp, extra in budgets:
                opts = RenderOptions(spp=spp, max_depth=1, device="cpu", resolution=res, extra=dict(extra))
                img, t = timed(name, scene, dscene, opts, args.reps if spp <= 256 else 1)
                row = {"scene": file, "method": name, "spp": spp, "extra": extra, "seconds": t, **all_errors(img, ref)}
                rows.append(row)
                print(f"equal err  {file:18s} {name:15s} spp {spp:5d} {t * 1e3:9.2f} ms relMSE {row['relmse']:.3e} "
                      f"{extra or ''}", flush=True)
    return rows


def summarise(rows: list[dict]) -> dict:
    """Per scene: our analytic method's time (the fastest of its rows at or below Mitsuba's
    largest budget's error, else its most accurate), Mitsuba's time at that budget, and
    Mitsuba's first spp at our error."""
    out = {}
    for scene in sorted({r["scene"] for r in rows}):
        mits = sorted((r for r in rows if r["scene"] == scene and r["method"] == "mitsuba-direct"), key=lambda r: r["spp"])
        ours = [r for r in rows if r["scene"] == scene and r["method"] != "mitsuba-direct"]
        top = mits[-1]
        good = [r for r in ours if r["relmse"] <= top["relmse"]]
        ltc = min(good, key=lambda r: r["seconds"]) if good else min(ours, key=lambda r: r["relmse"])
        reach = next((r for r in mits if r["relmse"] <= ltc["relmse"]), None)
        out[scene] = {"method": ltc["method"], "spp": ltc["spp"], "extra": ltc.get("extra", {}),
                      "ltc_seconds": ltc["seconds"], "ltc_relmse": ltc["relmse"],
                      "mitsuba_max_spp": top["spp"], "mitsuba_max_seconds": top["seconds"], "mitsuba_max_relmse": top["relmse"],
                      "speedup_vs_mitsuba_max": top["seconds"] / ltc["seconds"],
                      "ltc_error_not_above_mitsuba_max": ltc["relmse"] <= top["relmse"],
                      "mitsuba_spp_to_reach_ltc": reach["spp"] if reach else None}
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--resolution", type=int, nargs=2, default=[64, 64])
    ap.add_argument("--spp", type=int, default=64, help="equal-spp budget")
    ap.add_argument("--sweep", type=int, nargs="*", default=[1, 4, 16, 64, 256, 1024, 4096])
    ap.add_argument("--ref-spp", type=int, default=16384)
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--threads", type=int, default=None, help="Mitsuba's thread count (default: all cores)")
    args = ap.parse_args(argv)
    _load_methods()
    from .peers import methods as peers

    if peers.mi is None:
        raise SystemExit("benchmarks.peers_compare: Mitsuba 3 is not available (pip install warp-pbr[peers])")
    import drjit as dr

    if args.threads:
        dr.set_thread_count(args.threads)
    record = {**provenance("cpu"), "mitsuba": peers.mi.__version__, "variant": peers.mi.variant(),
              "mitsuba_threads": dr.thread_count(), "warp_cpu_threads": 1, "resolution": args.resolution,
              "equal_spp": equal_spp(args)}
    record["equal_error"] = equal_error(args)
    record["equal_error_summary"] = summarise(record["equal_error"])
    print("wrote", save(f"peers_cpu_mitsuba{dr.thread_count()}t", record))
    return record


if __name__ == "__main__":
    main()
