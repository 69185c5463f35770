"""Time against error for every registered method, next to full path tracing.

    python -m benchmarks.run                        # bundled scenes, all methods, this machine
    python -m benchmarks.run --quick                # the small CPU run CI uses
    python -m benchmarks.run --device cuda:0 --resolution 1920 1080 --spp 1 4 16 64 256

Methods are those registered with usd_scenes.render.register: adding one there adds it here.
Each measurement is the median wall-clock time of --reps runs with the device synchronised,
after a warm-up run whose time (compilation included) is reported separately. Errors are
MSE, relMSE, bias (DESIGN.md) and HDR-FLIP when flip-evaluator is installed, against a
converged PT reference cached under benchmarks/cache/ by content hash.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import warp as wp

import usd_scenes
from usd_scenes.device import upload
from usd_scenes.render import METHODS, MethodUnavailable, RenderOptions, _load_methods, image_size

from .common import provenance, save
from .metrics import all_errors
from .references import reference
from .report import write_report

BUNDLED = ["default.usda", "unoccluded.usda", "lambert_rect.usda", "shadow_box.usda", "mesh_light.usda", "hair_small.usda"]


def applicable(method: str, scene) -> bool:
    """Hair methods need curves; the mesh methods would ignore curves; peers take both."""
    if method.startswith("mitsuba"):
        return True
    return method.startswith("hair") == bool(scene.curves)


def peak_memory(device: str) -> int | None:
    if wp.get_device(device).is_cuda:
        return int(wp.get_mempool_used_mem_high(device))
    import resource

    return int(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss) * 1024  # process peak RSS


def time_method(fn, scene, dscene, opts, reps):
    t0 = time.perf_counter()
    fn(scene, dscene, opts)  # warm-up: compiles kernels, loads tables
    wp.synchronize_device(dscene.device)
    warmup = time.perf_counter() - t0
    times, img, stats = [], None, {}
    for r in range(reps):
        opts.seed = 1000 + r  # independent noise per repetition, same cost
        t0 = time.perf_counter()
        img, stats = fn(scene, dscene, opts)
        wp.synchronize_device(dscene.device)
        times.append(time.perf_counter() - t0)
    return img, stats, float(np.median(times)), times, warmup


def bench_scene(path, methods, budgets, args, device):
    scene = usd_scenes.load(path)
    res = tuple(args.resolution) if args.resolution else image_size(scene, RenderOptions())
    ref, ref_info = reference(path, res, args.ref_spp, args.max_depth, device)
    dscene = upload(scene, device)
    rows, skipped = [], []
    for name in methods:
        m = METHODS[name]
        if not applicable(name, scene):
            continue
        for spp in budgets:  # analytic methods: spp = camera rays per pixel (antialiasing)
            opts = RenderOptions(spp=spp, max_depth=args.max_depth, device=device, resolution=res)
            try:
                img, stats, med, times, warm = time_method(m.fn, scene, dscene, opts, args.reps)
            except MethodUnavailable as e:  # e.g. an aniso scene before its table exists
                print(f"{Path(path).name:18s} {name:11s} skipped: {e}", flush=True)
                skipped.append({"scene": Path(path).name, "method": name, "reason": str(e)})
                break
            row = {"scene": Path(path).name, "method": name, "spp": spp, "seconds": med, "times": times,
                   "warmup_seconds": warm, "peak_memory_bytes": peak_memory(device),
                   "stages": stats.get("stages", {}), "skipped": stats.get("skipped", {}),
                   "rejected_samples": stats.get("rejected_samples", 0), **all_errors(img, ref)}
            rows.append(row)
            print(f"{row['scene']:18s} {name:11s} spp {spp:5d}: {med*1e3:9.2f} ms  relMSE {row['relmse']:.3e}  "
                  f"bias {row['bias']:.2e}", flush=True)
    return rows, {**ref_info, "resolution": list(res), "skipped_methods": skipped}


def parse_args(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenes", nargs="*", default=None, help="USD files (default: the bundled benchmark scenes)")
    ap.add_argument("--methods", nargs="*", default=None, help="registered methods (default: all available)")
    ap.add_argument("--spp", type=int, nargs="*", default=[1, 4, 16, 64], help="sample budgets for stochastic methods")
    ap.add_argument("--seconds", type=float, nargs="*", default=None, help="time budgets instead of --spp (converted with a 1-spp timing)")
    ap.add_argument("--device", default=None)
    ap.add_argument("--resolution", type=int, nargs=2, default=None)
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--ref-spp", type=int, default=4096)
    ap.add_argument("--max-depth", type=int, default=1, help="1 = direct lighting, what the analytic methods compute")
    ap.add_argument("--quick", action="store_true", help="tiny CPU run (< 2 min) that keeps the harness working")
    ap.add_argument("--out", default=None, help="results folder (default benchmarks/results)")
    ap.add_argument("--no-report", action="store_true", help="do not regenerate the tables in RESULTS.md")
    args = ap.parse_args(argv)
    if args.quick:
        args.scenes = args.scenes or [usd_scenes.default_scene_path().replace("default.usda", "lambert_rect.usda")]
        args.device, args.resolution, args.spp, args.reps, args.ref_spp = "cpu", (24, 24), [1, 4], 1, 256
    return args


def seconds_to_spp(path, seconds, args, device):
    """Budgets in seconds become spp through a timed 1-spp PT run."""
    scene = usd_scenes.load(path)
    res = tuple(args.resolution) if args.resolution else image_size(scene, RenderOptions())
    dscene = upload(scene, device)
    opts = RenderOptions(spp=1, max_depth=args.max_depth, device=device, resolution=res)
    _, _, t1, _, _ = time_method(METHODS["pt"].fn, scene, dscene, opts, 1)
    return sorted({max(1, int(round(s / max(t1, 1e-9)))) for s in seconds})


def main(argv=None):
    args = parse_args(argv)
    _load_methods()
    from .peers import methods as _peers  # noqa: F401  (Mitsuba peers; registers nothing without it)
    device = str(wp.get_device(args.device))
    available = [n for n, m in METHODS.items() if m.fn is not None]
    methods = args.methods or available
    missing = [n for n in methods if n not in available]
    if missing:
        raise SystemExit(f"benchmarks.run: methods not available: {', '.join(missing)} (available: {', '.join(available)})")
    data = Path(usd_scenes.default_scene_path()).parent
    scenes = args.scenes or [str(data / s) for s in BUNDLED]
    record = {**provenance(device), "methods": methods, "max_depth": args.max_depth, "quick": args.quick, "scenes": {}}
    out = Path(args.out) if args.out else None
    name = f"harness_{'quick_' if args.quick else ''}{device.replace(':', '')}"
    for path in scenes:
        budgets = seconds_to_spp(path, args.seconds, args, device) if args.seconds else sorted(args.spp)
        rows, ref = bench_scene(path, methods, budgets, args, device)
        record["scenes"][Path(path).name] = {"reference": ref, "rows": rows}
        # Saved after every scene, so a run cut short (a time limit) keeps what it measured.
        saved = save(name, record) if out is None else _save_to(out, name, record)
    print("wrote", saved)
    if not args.no_report:
        print("report:", write_report(record, results_md=None if out is None else out / "RESULTS.md",
                                      plots=None if out is None else out / "plots"))
    return record


def _save_to(folder: Path, name: str, record: dict) -> Path:
    import json

    folder.mkdir(parents=True, exist_ok=True)
    p = folder / f"{name}.json"
    p.write_text(json.dumps(record, indent=2, default=float))
    return p


if __name__ == "__main__":
    main()
