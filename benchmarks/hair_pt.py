"""hair-pt benchmark on procedural hair (generated here, never committed): the head, lights,
camera and hair material of usd_scenes/data/hair_small.usda with N strands in place of its own.

  primary    camera-ray curve intersection rays/s per segment-split aspect (BVH quality)
  frame      one W x H image at S spp, default depth (100): time, rays/s, path lengths, per
             --tracers (megakernel, wavefront, wavefront-fused, wavefront-sorted: one after another in this run, images
             compared; each wavefront tracer once more with its kernels timed)
  depth      frame time against max_depth (the marginal cost of deeper bounces)
  e_share    E's share of L (luminance) at beta = 1, 5, 13, from the same paths as L

Compilation and BVH builds are excluded from every time; times are medians of --reps.

    python -m benchmarks.hair_pt --device cuda:0                      # 100k strands, 1024^2, 256 spp
    python -m benchmarks.hair_pt --device cpu --strands 2000 --resolution 48 36 --spp 4 --reps 1
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import warp as wp

import usd_scenes
from usd_scenes.device import upload
from warp_hair import pathtrace
from warp_hair.curve_traversal import curves_any_hit, curves_closest_hit
from warp_hair.curves import TREE_BUILDERS, CurveBVH, CurveGeometry, curves_to_segments
from warp_hair.generate import hair_on_sphere
from warp_hair.hair_device import DEFAULT_SPLIT_ASPECT, upload_hair
from warp_ltc import occupancy
from warp_ltc.camera import CameraData, camera_data, camera_ray_dir

from .common import median_time, provenance, save

LUM = np.array([0.2126, 0.7152, 0.0722])
SECTIONS = ["primary", "secondary", "frame", "depth", "e_share"]


@wp.kernel
def primary_kernel(g: CurveGeometry, cam: CameraData, width: int, height: int, hits: wp.array[wp.int32]):
    pix = wp.tid()
    d = camera_ray_dir(cam, float(pix % width) + 0.5, float(pix // width) + 0.5, width, height)
    h = curves_closest_hit(g, cam.origin, d, 1.0e30, -1, 0.0)
    hits[pix] = wp.where(h.seg >= 0, 1, 0)


@wp.kernel
def secondary_kernel(g: CurveGeometry, cam: CameraData, width: int, height: int, mode: int, hits: wp.array[wp.int32]):
    """mode 0: the camera ray only; 1: plus a closest-hit ray and 2: plus an any-hit ray in a
    uniform random direction from the fibre it hit (as a path's exit and shadow rays start)."""
    pix = wp.tid()
    d = camera_ray_dir(cam, float(pix % width) + 0.5, float(pix // width) + 0.5, width, height)
    h = curves_closest_hit(g, cam.origin, d, 1.0e30, -1, 0.0)
    if h.seg < 0 or mode == 0:
        return
    rng = wp.rand_init(17, pix)
    w = wp.sample_unit_sphere_surface(rng)
    if mode == 1:
        hits[pix] = wp.where(curves_closest_hit(g, h.axis, w, 1.0e30, h.seg, 2.0 * h.radius).seg >= 0, 1, 0)
    else:
        hits[pix] = wp.where(curves_any_hit(g, h.axis, w, 1.0e30, h.seg, 2.0 * h.radius), 1, 0)


def hair_scene(strands: int, style: str, melanin=None):
    scene = usd_scenes.load(usd_scenes.default_scene_path().rsplit("/", 1)[0] + "/hair_small.usda")
    c = hair_on_sphere(strands, style=style, points=8 if style == "straight" else 24, seed=0)
    c.material = scene.curves[0].material
    scene.curves = [c]
    return with_melanin(scene, melanin) if melanin is not None else scene


def with_melanin(scene, melanin):
    """Every hair material's melanin set to (eumelanin, pheomelanin), e.g. 0.05 0.05: blond hair,
    where long paths carry most of the light (the regime the learned methods target)."""
    for c in scene.curves:
        scene.materials[c.material].hair.update(eumelanin=melanin[0], pheomelanin=melanin[1], sigma_a=None)
    return scene


def timed_launch(kernel, n, inputs, device, reps) -> float:
    """Median seconds of one synchronised launch, after a warm-up launch."""
    wp.launch(kernel, n, inputs, device=device)
    wp.synchronize_device(device)

    def run():
        t0 = time.perf_counter()
        wp.launch(kernel, n, inputs, device=device)
        wp.synchronize_device(device)
        return time.perf_counter() - t0

    return median_time(run, reps)[0]


def primary(scene, device, w, h, reps, aspects):
    seg = curves_to_segments(scene.curves)
    cam = camera_data(scene.camera, w, h)
    rows = []
    for a in aspects:
        bvh = CurveBVH(seg, device, a)
        hits = wp.zeros(w * h, dtype=wp.int32, device=device)
        med = timed_launch(primary_kernel, w * h, [bvh.geometry, cam, w, h, hits], device, reps)
        rows.append({"split_aspect": a, "segments": len(bvh.segments.p0), "seconds": med,
                     "rays_per_second": w * h / med, "hit_fraction": float(hits.numpy().mean())})
        print(f"primary split {a}: {rows[-1]['segments']} segments, {rows[-1]['rays_per_second'] / 1e6:.2f} M rays/s", flush=True)
    return rows


def _hair_mask(bvh, cam, w, h, device):
    hits = wp.zeros(w * h, dtype=wp.int32, device=device)
    wp.launch(primary_kernel, w * h, [bvh.geometry, cam, w, h, hits], device=device)
    return hits.numpy()


def secondary(scene, device, w, h, reps, aspect, builder="ploc"):
    """Incoherent rays leaving the fibres (what path tracing traces), against camera rays: their
    rates are (hair pixels) / (time with them - time of the camera rays alone). One row."""
    t0 = time.perf_counter()
    bvh = CurveBVH(curves_to_segments(scene.curves), device, aspect, builder)
    wp.synchronize_device(device)
    build = time.perf_counter() - t0
    return [_secondary_row(bvh, scene.camera, device, w, h, reps, aspect, build)]


def _secondary_row(bvh, camera, device, w, h, reps, aspect, build):
    cam = camera_data(camera, w, h)
    hits = wp.zeros(w * h, dtype=wp.int32, device=device)
    times = {}
    for mode in (0, 1, 2):
        times[mode] = timed_launch(secondary_kernel, w * h, [bvh.geometry, cam, w, h, mode, hits], device, reps)
    n_hair = float(np.count_nonzero(_hair_mask(bvh, cam, w, h, device)))
    row = {"split_aspect": aspect, "build_seconds": build, "tree_build_seconds": bvh.build_seconds, "tree_depth": bvh.depth, "camera_seconds": times[0],
           "camera_rays_per_second": w * h / times[0], "hair_pixels": int(n_hair),
           # nan where the difference is lost in timing noise (tiny CPU runs)
           "closest_hit_rays_per_second": n_hair / (times[1] - times[0]) if times[1] > times[0] else float("nan"),
           "any_hit_rays_per_second": n_hair / (times[2] - times[0]) if times[2] > times[0] else float("nan")}
    print(f"secondary (split {aspect}, build {build:.2f} s, tree depth {bvh.depth}): {n_hair:.0f} hair pixels, "
          f"camera {row['camera_rays_per_second'] / 1e6:.3g} M rays/s, closest-hit {row['closest_hit_rays_per_second'] / 1e6:.3g} M rays/s, "
          f"any-hit {row['any_hit_rays_per_second'] / 1e6:.3g} M rays/s", flush=True)
    return row


def frame(hair, dscene, camera, w, h, spp, reps, **kw):
    out = {}

    def run():
        img, st = pathtrace.render_hair_pt(dscene, hair, camera, w, h, spp=spp, **kw)
        out.update(st, img=img)
        return st["seconds"]

    med, times = median_time(run, reps)
    st = out
    hist = np.asarray(st["path_length_histogram"])
    cdf = np.cumsum(hist) / hist.sum()
    seen = st["_hair_coverage"] > 0.5  # E's share where the camera sees hair, not the dome
    return {"spp": spp, "resolution": [w, h], "seconds": med, "samples_per_launch": kw.get("samples_per_launch"),
            "tracer": st["tracer"], "waves": st["waves"], "_img": st["img"],
            "times": times, "rays": st["rays"],
            "rays_per_second": st["rays"] / med, "samples_per_second": w * h * spp / med,
            "mean_path_length": st["mean_path_length"], "p99_path_length": int(np.searchsorted(cdf, 0.99)),
            "max_path_length": int(np.nonzero(hist)[0].max()), "rr_kills": st["rr_kills"],
            "rejected_samples": st["rejected_samples"], "path_length_histogram": hist.tolist(),
            "e_share": _share(st["_E"], st["img"]), "e_share_hair_pixels": _share(st["_E"][seen], st["img"][seen]),
            "hair_pixels": int(seen.sum()), "image_mean": st["img"].mean(axis=(0, 1)).tolist(),
            "non_finite_pixels": int((~np.isfinite(st["img"])).any(-1).sum())}


def _share(e, l):
    return float((e @ LUM).sum() / max((l @ LUM).sum(), 1e-30))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--device", default=None)
    ap.add_argument("--strands", type=int, default=100_000)
    ap.add_argument("--style", choices=["straight", "curly"], default="straight")
    ap.add_argument("--resolution", type=int, nargs=2, default=(1024, 1024))
    ap.add_argument("--spp", type=int, default=256)
    ap.add_argument("--aux-spp", type=int, default=16, help="spp of the depth and e_share runs")
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--melanin", type=float, nargs=2, metavar=("EU", "PHEO"), default=None,
                    help="override the hair's melanin concentrations (default: hair_small's 0.3 0.2)")
    ap.add_argument("--sections", nargs="+", default=SECTIONS, choices=SECTIONS)
    ap.add_argument("--samples-per-launch", type=int, default=pathtrace.SAMPLES_PER_LAUNCH,
                    help="paths per pixel per launch of the frame (1: no path regeneration across samples)")
    ap.add_argument("--builder", choices=sorted(TREE_BUILDERS), default="ploc",
                    help="fibre tree build of the secondary and frame sections (radix: the LBVH, for comparison)")
    ap.add_argument("--split-aspect", type=float, default=DEFAULT_SPLIT_ASPECT,
                    help="secondary and frame sections: split segments whose box is longer than this x its width (0: none)")
    ap.add_argument("--tag", default="", help="appended to the record's name (keeps earlier records)")
    ap.add_argument("--tracers", nargs="+", default=["megakernel"], choices=pathtrace.TRACERS,
                    help="frame section: one row per tracer (the depth and e_share sections use the first)")
    args = ap.parse_args()
    device = str(wp.get_device(args.device))
    w, h = args.resolution
    scene = hair_scene(args.strands, args.style, args.melanin)
    rec = {**provenance(device), "kernel_options": occupancy.kernel_options("hair_pt"), "strands": args.strands, "style": args.style, "melanin": args.melanin, "builder": args.builder}
    name = f"hair_pt_{device.replace(':', '')}{'' if args.builder == 'ploc' else '_' + args.builder}{'_' + args.tag if args.tag else ''}"
    on = set(args.sections)
    split = args.split_aspect or None
    if "primary" in on:
        rec["primary"] = primary(scene, device, w, h, args.reps, [None, 2.0, 8.0, 16.0])
    if "secondary" in on:
        rec["secondary"] = secondary(scene, device, w, h, args.reps, split, args.builder)
    save(name, rec)  # after each section: a run cut short keeps what it measured
    dscene = upload(scene, device)
    t0 = time.perf_counter()
    hair = upload_hair(scene, device, split, builder=args.builder)
    wp.synchronize_device(device)
    rec.update(segments=hair.segments, split_aspect=split, curve_bvh_seconds=time.perf_counter() - t0)
    for tr in args.tracers:  # compile + warm-up
        pathtrace.render_hair_pt(dscene, hair, scene.camera, 8, 8, spp=1, tracer=tr)
    if "frame" in on:
        rows = [frame(hair, dscene, scene.camera, w, h, args.spp, args.reps,
                      samples_per_launch=args.samples_per_launch, tracer=tr) for tr in args.tracers]
        first = rows[0]["_img"]
        for f in rows:
            f["same_image_as_first"] = bool(np.array_equal(f.pop("_img"), first))
            print(f"frame {w}x{h} {args.spp} spp, {f['tracer']}: {f['seconds']:.2f} s, {f['rays_per_second'] / 1e9:.3f} G rays/s, "
                  f"mean path length {f['mean_path_length']:.2f} (p99 {f['p99_path_length']}, max {f['max_path_length']}), "
                  f"waves {f['waves']}, same image as {rows[0]['tracer']}: {f['same_image_as_first']}", flush=True)
        rec["frame"], rec["frames"] = rows[0], rows
        rec["wavefront_stages"] = {}
        for tr in (t for t in args.tracers if t.startswith("wavefront")):  # one more run, each kernel timed (events)
            st = pathtrace.render_hair_pt(dscene, hair, scene.camera, w, h, spp=args.spp, tracer=tr, profile=True)[1]
            tot = sum(st["stage_seconds"].values())
            rec["wavefront_stages"][tr] = {"seconds": st["seconds"], "stage_seconds": st["stage_seconds"],
                                           "stage_shares": {k: v / tot for k, v in st["stage_seconds"].items()}}
            print(f"{tr} stages:", {k: f"{v:.3f} s" for k, v in st["stage_seconds"].items()}, f"(frame {st['seconds']:.2f} s)", flush=True)
        save(name, rec)
    if "depth" in on:
        rec["depth"] = []
        for k in (1, 2, 4, 8, 16, 32, 100):
            r = frame(hair, dscene, scene.camera, w, h, args.aux_spp, args.reps, max_depth=k, tracer=args.tracers[0])
            rec["depth"].append({"max_depth": k, "seconds": r["seconds"], "rays_per_second": r["rays_per_second"]})
            print(f"depth {k:3d}: {r['seconds'] * 1e3:9.2f} ms at {args.aux_spp} spp", flush=True)
        save(name, rec)
    if "e_share" in on:
        rec["e_share"] = []
        for beta in (1, 5, 13):
            r = frame(hair, dscene, scene.camera, w, h, args.aux_spp, 1, beta=beta, tracer=args.tracers[0])
            rec["e_share"].append({"beta": beta, "spp": args.aux_spp, **{k: r[k] for k in ("e_share", "e_share_hair_pixels", "hair_pixels")}})
            print(f"beta {beta:2d}: E / L = {r['e_share']:.4f} (image), {r['e_share_hair_pixels']:.4f} (hair pixels)", flush=True)
    print("wrote", save(name, rec))


if __name__ == "__main__":
    main()
