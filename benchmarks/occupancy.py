"""Register caps against time for the large kernels (warp_ltc/occupancy.py), in one process, so
that every cap of a kernel is timed on the same card in the same run:

- pt: reference PT, 1080p 16 spp, depth 1, default scene and the 100k-triangle dense scene;
- ltc: the 16-rect-light 1080p frame of benchmarks.ltc_throughput (iso);
- ltc_shadow: the 1080p frame of benchmarks.ltc_shadow (12 occluders, 4 lights), culled and not;
- hair_pt: benchmarks.hair_pt's frame, 100k strands, 512 x 512, 16 spp.

Each row also checks that the capped kernel's image equals the uncapped one's to float32
rounding (a cap changes registers, not arithmetic).

    python -m benchmarks.occupancy --device cuda:0 --kernels pt ltc ltc_shadow hair_pt --caps 0 128 80 64
"""

from __future__ import annotations

import argparse

import numpy as np
import warp as wp

from warp_ltc import occupancy

from .common import median_time, provenance, save


def size(w, h, scale):
    return max(int(w * scale), 8), max(int(h * scale), 8)


def pt_case(device, reps, scale):
    import usd_scenes
    from usd_scenes.device import upload
    from warp_ltc import reference
    from .pt_throughput import dense_scene

    scenes = {"default": usd_scenes.load(usd_scenes.default_scene_path()), "dense": dense_scene(int(100_000 * scale))}
    uploaded = {k: upload(s, device) for k, s in scenes.items()}

    def run():
        out = {}
        for name, scene in scenes.items():
            ds = uploaded[name]
            reference.render_pt(ds, scene.camera, 64, 36, spp=1, max_depth=1, progress=False)  # load
            last = {}

            def one():
                last["img"], last["st"] = reference.render_pt(ds, scene.camera, *size(1920, 1080, scale), spp=16, max_depth=1, progress=False)
                return last["st"]["seconds"]

            med, _ = median_time(one, reps)
            k = last["st"]["rays_by_kind"]
            out[name] = {"seconds": med, "camera_shadow_rays_per_second": (k["camera"] + k["shadow"]) / med,
                         "image": last["img"]}
        return out
    return run


def ltc_case(device, reps, scale):
    from .ltc_throughput import measure

    def run():
        return {"rect16": {"seconds": measure("rect", False, device, *size(1920, 1080, scale), 4, reps)["median_seconds"]}}
    return run


def ltc_shadow_case(device, reps, scale):
    from warp_ltc import shadow
    from .ltc_shadow import Shadowed, frame_scene

    s = Shadowed(frame_scene(), device)

    def run():
        out = {}
        for name, kw in (("frame", {}), ("frame_no_cull", {"cull": False})):
            img, _, med = s.timed(*size(1920, 1080, scale), reps, vis=shadow.VIS_SHADOWS, **kw)
            out[name] = {"seconds": med, "image": img}
        return out
    return run


def hair_pt_case(device, reps, scale):
    from usd_scenes.device import upload
    from warp_hair import pathtrace
    from warp_hair.hair_device import upload_hair
    from .hair_pt import hair_scene

    scene = hair_scene(max(int(100_000 * scale), 100), "straight")
    ds, hair = upload(scene, device), upload_hair(scene, device)

    def run():
        pathtrace.render_hair_pt(ds, hair, scene.camera, 8, 8, spp=1)  # load
        last = {}

        def one():
            last["img"], last["st"] = pathtrace.render_hair_pt(ds, hair, scene.camera, *size(512, 512, scale), spp=16)
            return last["st"]["seconds"]

        med, _ = median_time(one, reps)
        return {"frame": {"seconds": med, "rays_per_second": last["st"]["rays"] / med, "image": last["img"]}}
    return run


CASES = {"pt": pt_case, "ltc": ltc_case, "ltc_shadow": ltc_shadow_case, "hair_pt": hair_pt_case}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--device", default=None)
    ap.add_argument("--kernels", nargs="+", default=list(CASES), choices=list(CASES))
    ap.add_argument("--caps", type=int, nargs="+", default=[0, 128, 80, 64], help="0: no cap")
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--scale", type=float, default=1.0, help="image sides and scene sizes x this (CPU: 0.05)")
    args = ap.parse_args()
    wp.config.log_level = wp.LOG_WARNING
    device = str(wp.get_device(args.device))
    rec = {**provenance(device), "rows": []}
    name = f"occupancy_{device.replace(':', '')}"
    for kern in args.kernels:
        run = CASES[kern](device, args.reps, args.scale)
        base = {}
        for cap in args.caps:
            occupancy.CAPS[kern] = cap or None
            res = run()
            for case, r in res.items():
                img = r.pop("image", None)
                if img is not None:
                    if cap == args.caps[0]:
                        base[case] = img
                    r["max_abs_diff_vs_first_cap"] = float(np.max(np.abs(img - base[case])))
                row = {"kernel": kern, "cap": cap, "case": case, **r}
                rec["rows"].append(row)
                extra = "  ".join(f"{k} {v:.4g}" for k, v in r.items() if k != "seconds")
                print(f"{kern:10s} cap {cap:3d} {case:14s} {r['seconds'] * 1e3:9.2f} ms  {extra}", flush=True)
            save(name, rec)
        occupancy.CAPS[kern] = None
    print("wrote", save(name, rec))


if __name__ == "__main__":
    main()
