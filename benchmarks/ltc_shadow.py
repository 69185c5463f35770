"""`ltc-shadow` performance: equal-time error against MC shadow rays, the 1080p frame with 12
occluders and 4 lights, a per-kernel stage breakdown, and what culling saves.

1. Equal time, per bundled shadow scene: the reference is the PT (max_depth 1, light + BSDF
   sampling, MIS) at --ref-spp. ltc-shadow's kernel time T (median) buys the PT floor(T / t_spp)
   samples per pixel (at least 1, which then takes longer than T: reported as such); both images
   are scored against the reference. mse_corrected subtracts the reference's own noise (the mean
   of its per-pixel variance of the mean), which is in both MSEs. grid_variants: the 1 x 1 and
   2 x 2 grids, and the 1 x 1 grid with neighbour edges multisampled at 16 x 16, each against
   the PT at its own equal time.
2. Frame: built here, a floor, 12 boxes (three of them GGX) under 2 rect, 1 disk and 1 sphere
   light; 1 camera ray per pixel. Rows: ltc (no visibility), ltc-shadow analytic, with culling
   off (no BVH: every part is tested, no light-level skip), with per-triangle occluder parts,
   and visibility rays:N. Stage breakdown: the `ltc` row is camera rays + unshadowed LTC; then
   the same kernel stopped after culling, after the silhouettes, after the set difference
   (occluders.STAGE_*), and the whole: each stage is the time it adds. Counters split the work
   (parts tested / culled / overlapping, pieces).

    python -m benchmarks.ltc_shadow --device cuda:0
    python -m benchmarks.ltc_shadow --device cpu --quick
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
import warp as wp

import usd_scenes
from usd_scenes.device import SceneData, upload
from usd_scenes.scene import Camera, Light, LightKind, Material, Mesh, Scene
from warp_ltc import camera_launch, reference, shade, shade_data, shadow, shadow_data
from warp_ltc.camera import CameraData, camera_data, camera_ray_dir
from warp_ltc.emitters import emission_along_ray
from warp_ltc.occluders import STAGE_ALL, STAGE_CULL, STAGE_DIFFERENCE, STAGE_NAMES, STAGE_SILHOUETTES

from .common import median_time, provenance, save
from .metrics import all_errors, bias, mse, rel_mse

DOWN = np.array([[1.0, 0, 0], [0, 0, 1], [0, -1, 0]])  # local -Z -> world -Y


@wp.kernel(enable_backward=False)
def edge_kernel(scene: SceneData, cam: CameraData, mesh_of: wp.array[int], width: int, height: int, k: int,
                edge: wp.array[int]):
    """1 where a k x k grid of rays in the pixel sees more than one facet (or a facet and a light)."""
    pix = wp.tid()
    first = int(-3)
    for s in range(k * k):
        d = camera_ray_dir(cam, float(pix % width) + (float(s % k) + 0.5) / float(k),
                           float(pix // width) + (float(s // k) + 0.5) / float(k), width, height)
        q = wp.mesh_query_ray(scene.mesh, cam.origin, d, 1.0e30)
        ident = wp.where(q.result, mesh_of[wp.where(q.result, q.face, 0)], -1)
        e = emission_along_ray(scene, cam.origin, d, wp.where(q.result, q.t, 1.0e30), 0.0, 0)
        if e[0] + e[1] + e[2] > 0.0:
            ident = -2
        if s == 0:
            first = ident
        elif ident != first:
            edge[pix] = 1


def interior_mask(s, w, h, k=8) -> np.ndarray:
    """(H, W) True away from geometric edges (dilated by a pixel): there a stratified pixel
    grid and the PT's box filter differ by the grid's aliasing, which is no shading error."""
    facets = []  # per triangle: its plane (rounded), so that a box's faces count as different surfaces
    for i, m in enumerate(s.scene.meshes):
        p = m.points.astype(np.float64)[m.triangles]
        n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
        n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
        facets.append(np.column_stack([np.full(len(n), i), np.round(n, 3), np.round(np.sum(n * p[:, 0], 1), 3)]))
    mesh_of = np.unique(np.concatenate(facets), axis=0, return_inverse=True)[1].ravel().astype(np.int32)
    edge = wp.zeros(w * h, dtype=int, device=s.dscene.device)
    wp.launch(edge_kernel, w * h, device=s.dscene.device, inputs=[
        s.dscene.data, camera_data(s.scene.camera, w, h), wp.array(mesh_of, dtype=int, device=s.dscene.device), w, h, k,
        edge])
    e = np.pad(edge.numpy().reshape(h, w).astype(bool), 1)
    return ~(e[1:-1, 1:-1] | e[:-2, 1:-1] | e[2:, 1:-1] | e[1:-1, :-2] | e[1:-1, 2:])


def box(path, center, half, material) -> Mesh:
    p = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], np.float32) * half + center
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    return Mesh(path, p.astype(np.float32), np.array([t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))],
                                                     np.int32), material=material)


def frame_scene() -> Scene:
    """12 boxes on a 4 x 3 grid (some floating), 4 lights, a camera at 35 degrees."""
    floor = Mesh("/floor", np.array([[-20, 0, 20], [20, 0, 20], [20, 0, -20], [-20, 0, -20]], np.float32),
                 np.array([[0, 1, 2], [0, 2, 3]], np.int32), material=0)
    rng = np.random.default_rng(12)
    meshes = [floor]
    for i in range(12):
        half = rng.uniform(0.2, 0.5, 3)
        c = np.array([(i % 4 - 1.5) * 1.6, half[1] + (0.8 if i % 5 == 2 else 0.0), (i // 4 - 1.0) * 1.6])
        meshes.append(box(f"/box{i}", c, half, 1 if i % 4 == 3 else 0))
    mats = [Material("/diffuse", diffuse=(0.6, 0.6, 0.6), f0=(0.0, 0.0, 0.0), alpha_x=1.0, alpha_y=1.0),
            Material("/ggx", diffuse=(0.1, 0.1, 0.1), f0=(0.9, 0.8, 0.6), alpha_x=0.2, alpha_y=0.2)]

    def xf(p):
        m = np.eye(4)
        m[:3, :3], m[:3, 3] = DOWN, p
        return m

    lights = [Light("/rect0", LightKind.RECT, (8.0,) * 3, xf((-1.5, 3.0, -0.5)), width=1.0, height=0.6),
              Light("/rect1", LightKind.RECT, (6.0,) * 3, xf((2.0, 2.5, 1.0)), width=0.5, height=1.2),
              Light("/disk", LightKind.DISK, (10.0,) * 3, xf((0.0, 3.5, 2.0)), radius=0.4),
              Light("/sphere", LightKind.SPHERE, (30.0,) * 3, xf((2.5, 2.0, -2.0)), radius=0.2)]
    cam = np.eye(4)
    a = np.radians(35.0)
    cam[:3, :3] = np.array([[1, 0, 0], [0, np.cos(a), np.sin(a)], [0, -np.sin(a), np.cos(a)]])
    cam[:3, 3] = (0.0, 6.0, 8.5)
    return Scene("frame_12_occluders_4_lights", meshes, lights, mats,
                 camera=Camera(xform=cam, focal_length=20.0, horizontal_aperture=20.955, vertical_aperture=11.787))


class Shadowed:
    """Device data for one scene, so that repeated launches time the kernel only."""

    def __init__(self, scene, device, **kw):
        self.scene, self.dscene = scene, upload(scene, device)
        self.tabs = shade.load_tables(device, self.dscene.has_aniso)
        self.ltc = shade_data.build(scene, self.dscene)
        self.kw = kw
        self.shd = {}

    def run(self, w, h, k=1, vis=shadow.VIS_SHADOWS, refine=camera_launch.DEFAULT_EDGE_REFINE, neighbours=False, msaa=0,
            ratio=1, **kw):
        """(image, counters, seconds); the edge pixels refined land in self.edge_pixels; ratio: the
        specular ratio correction (warp_ltc.ltc_ratio) on or off; kw: shadow_data.build's."""
        self.ltc.data.ratio = ratio
        key = tuple(sorted({**self.kw, **kw}.items()))
        if vis != shadow.VIS_NONE and key not in self.shd:
            self.shd[key] = shadow_data.build(self.scene, self.dscene.device, **dict(key))
        img, counts, seconds, self.edge_pixels = camera_launch.launch_shading(
            self.dscene, self.ltc, self.shd.get(key), self.tabs, self.scene.camera, w, h, k, self.dscene.has_aniso,
            vis, refine, neighbours, msaa)
        return img, counts, seconds

    def timed(self, w, h, reps, k=1, vis=shadow.VIS_SHADOWS, **kw):
        img, counts, _ = self.run(w, h, k, vis, **kw)  # compile + warm-up
        med, times = median_time(lambda: self.run(w, h, k, vis, **kw)[2], reps)
        return img, counts, med


def equal_time(name, device, w, h, ref_spp, k, reps, images=None):
    """One scene's equal-time record; `images`, a dict, also receives the reference (and its
    per-pixel variance of the mean) and each ltc-shadow image, for analysis by region."""
    scene = usd_scenes.load(usd_scenes.default_scene_path().replace("default.usda", name))
    s = Shadowed(scene, device)
    variants = []  # other edge refinements, for comparison: time, MSE and edge pixels of each
    for r in (1, 2, 4, 8):
        if r != camera_launch.DEFAULT_EDGE_REFINE:
            im, _, t = s.timed(w, h, reps, k, refine=r)
            variants.append({"edge_refine": r, "seconds": t, "edge_pixels": s.edge_pixels, "image": im})
    img, counts, t_ltc = s.timed(w, h, reps, k)
    edge_pixels = s.edge_pixels
    wp.load_module(reference.pt_kernel().module, device=device)
    ref, rst = reference.render_pt(s.dscene, scene.camera, w, h, spp=ref_spp, seed=1, max_depth=1, progress=False,
                                   samples_per_launch=16)
    t_spp = rst["seconds"] / ref_spp
    spp = max(1, int(t_ltc / t_spp))
    pt, pst = reference.render_pt(s.dscene, scene.camera, w, h, spp=spp, seed=2, max_depth=1, progress=False)
    # Coarser camera-ray grids, each against the PT at its own equal time: the LTC's bias does
    # not shrink with time, so where it dominates a faster grid gains against the PT's noise.
    # The 1 x 1 grid also with its edges found against the neighbours' rays and multisampled
    # with 16 x 16 fine rays (`--edge-neighbours --edge-refine 16 --edge-msaa`).
    grids = []
    default = {"refine": 16, "neighbours": True, "msaa": camera_launch.parse_edge_msaa(True)}
    for kg, extra in ((1, {}), (2, {}), (1, default), (1, {**default, "ratio": 0})):
        if kg != k:
            im, _, tg = s.timed(w, h, reps, kg, **extra)
            n = max(1, int(tg / t_spp))
            pg, _ = reference.render_pt(s.dscene, scene.camera, w, h, spp=n, seed=3, max_depth=1, progress=False)
            if images is not None and extra:  # the 1 x 1 and 2 x 2 images are left out (the 16 MiB a file back)
                images[f"ltc_grid{kg}{'_msaa' if extra else ''}{'_plain' if extra.get('ratio') == 0 else ''}"] = im
            grids.append({"ltc_grid": kg, **extra, "seconds": tg, "edge_pixels": s.edge_pixels, "mse": mse(im, ref),
                          "pt_spp": n, "pt_mse": mse(pg, ref), "mse_ratio_pt_over_ltc": mse(pg, ref) / max(mse(im, ref), 1e-30)})
    noise = float(np.mean(rst["_variance_of_mean"]))
    inner = interior_mask(s, w, h)
    if images is not None:
        images.update(reference=ref, reference_variance_of_mean=rst["_variance_of_mean"], pt=pt, ltc_grid4=img,
                      interior=inner)
    noise_in = float(np.mean(rst["_variance_of_mean"][inner]))
    e_ltc, e_pt = all_errors(img, ref), all_errors(pt, ref)
    for e, x in ((e_ltc, img), (e_pt, pt)):
        e["mse_corrected"] = e["mse"] - noise
        e["interior"] = {"mse": mse(x[inner], ref[inner]), "relmse": rel_mse(x[inner], ref[inner]), "bias": bias(x[inner], ref[inner])}
        e["interior"]["mse_corrected"] = e["interior"]["mse"] - noise_in
    c = shadow.summarise(counts)
    return {"scene": name, "resolution": [w, h], "ltc_grid": k, "ltc_shadow_seconds": t_ltc, "pt_spp": spp,
            "pt_seconds": pst["seconds"], "ref_spp": ref_spp, "ref_noise_mse": noise, "ltc_shadow": e_ltc, "pt": e_pt,
            "mse_ratio_pt_over_ltc": e_pt["mse"] / max(e_ltc["mse"], 1e-30), "interior_fraction": float(inner.mean()),
            "interior_mse_ratio_pt_over_ltc": e_pt["interior"]["mse"] / max(e_ltc["interior"]["mse"], 1e-30),
            "fallback_pairs": c["fallback"], "pairs": c["pairs"], "edge_refine": camera_launch.DEFAULT_EDGE_REFINE,
            "edge_pixels": edge_pixels,
            "refine_variants": [{**{k_: v for k_, v in r.items() if k_ != "image"}, "mse": mse(r["image"], ref)}
                                for r in variants], "grid_variants": grids}


def frame(device, w, h, reps, rays):
    s = Shadowed(frame_scene(), device)
    rows = {}
    _, _, rows["ltc"] = s.timed(w, h, reps, vis=shadow.VIS_NONE)
    img, counts, rows["ltc_shadow"] = s.timed(w, h, reps)
    ref_img = img
    _, _, rows["ltc_shadow_plain_ltc"] = s.timed(w, h, reps, ratio=0)  # without ltc_ratio
    _, _, rows["ltc_plain_ltc"] = s.timed(w, h, reps, vis=shadow.VIS_NONE, ratio=0)
    _, c_nc, rows["ltc_shadow_no_cull"] = s.timed(w, h, reps, cull=False)
    _, c_tri, rows["ltc_shadow_per_triangle_parts"] = s.timed(w, h, reps, decompose=False)
    # Stage split by cutting the visibility work short after each stage (same kernel, so the
    # same registers; the cut images are wrong): each stage = the time it adds.
    cut = {k: s.timed(w, h, reps, stages=k)[2] for k in (STAGE_CULL, STAGE_SILHOUETTES, STAGE_DIFFERENCE)}
    cut[STAGE_ALL] = rows["ltc_shadow"]
    split = {"camera_rays_and_ltc": rows["ltc"]}
    before = rows["ltc"]
    for k in sorted(cut):
        split[STAGE_NAMES[k]] = cut[k] - before
        before = cut[k]
    diffs = {}
    for n in rays:
        im, _, rows[f"rays:{n}"] = s.timed(w, h, reps, rays=n)
        diffs[f"rays:{n}"] = float(np.sqrt(np.mean((im - ref_img) ** 2)))
    st = next(iter(s.shd.values())).stats
    return {"resolution": [w, h], "occluders": 12, "lights": 4, "median_seconds": rows,
            "visibility_seconds": rows["ltc_shadow"] - rows["ltc"], "stage_seconds": split,
            "stops_after_stage_seconds": {STAGE_NAMES[k]: v for k, v in cut.items()},
            "culling_saves_seconds": rows["ltc_shadow_no_cull"] - rows["ltc_shadow"],
            "counters": shadow.summarise(counts), "counters_no_cull": shadow.summarise(c_nc),
            "counters_per_triangle": shadow.summarise(c_tri), "occluder_stats": st, "rays_rms_vs_analytic": diffs}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--device", default=None)
    ap.add_argument("--quick", action="store_true", help="small sizes (CPU)")
    ap.add_argument("--reps", type=int, default=None)
    ap.add_argument("--sections", nargs="+", choices=["equal_time", "frame"], default=["equal_time", "frame"])
    ap.add_argument("--scenes", nargs="+", default=None, help="equal_time scenes (default shadow_box.usda, default.usda)")
    ap.add_argument("--resolution", type=int, nargs=2, default=None, help="equal_time resolution (default 512 512 on CUDA)")
    ap.add_argument("--ref-spp", type=int, default=None, help="equal_time reference spp (default 8192 on CUDA)")
    ap.add_argument("--save-images", default=None, metavar="DIR",
                    help="write DIR/<scene>_equal_time.npz: the reference, its variance of the mean and each image")
    ap.add_argument("--tag", default="", help="appended to the record's name (results/ltc_shadow_<device>[_TAG].json)")
    args = ap.parse_args()
    wp.config.log_level = wp.LOG_WARNING
    device = str(wp.get_device(args.device))
    cuda = device.startswith("cuda") and not args.quick
    reps = args.reps or (10 if cuda else 2)
    eq_res, ref_spp, fw, fh = ((512, 512), 8192, 1920, 1080) if cuda else ((32, 32), 256, 96, 54)
    t0 = time.perf_counter()
    eq_res, ref_spp = tuple(args.resolution or eq_res), args.ref_spp or ref_spp
    scenes = args.scenes or ["shadow_box.usda"] + (["default.usda"] if shade.aniso_table_available() else [])
    eq = []
    for name in scenes if "equal_time" in args.sections else []:
        images = {} if args.save_images else None
        r = equal_time(name, device, *eq_res, ref_spp, 4, reps, images)
        eq.append(r)
        if images:
            os.makedirs(args.save_images, exist_ok=True)
            np.savez_compressed(os.path.join(args.save_images, name.replace(".usda", "") + "_equal_time.npz"),
                                **{k: np.asarray(v, np.float32) for k, v in images.items()})
        print(f"{name}: ltc-shadow {r['ltc_shadow_seconds'] * 1e3:.2f} ms (4x4 grid), MSE {r['ltc_shadow']['mse']:.3e} | "
              f"PT {r['pt_spp']} spp {r['pt_seconds'] * 1e3:.2f} ms, MSE {r['pt']['mse']:.3e} | ratio "
              f"{r['mse_ratio_pt_over_ltc']:.1f} (ref noise {r['ref_noise_mse']:.1e}); interior ({r['interior_fraction']:.2f}"
              f" of pixels) MSE {r['ltc_shadow']['interior']['mse']:.3e} vs {r['pt']['interior']['mse']:.3e}, ratio "
              f"{r['interior_mse_ratio_pt_over_ltc']:.1f}; fallback pairs {r['fallback_pairs']} of {r['pairs']}; "
              f"{r['edge_pixels']} edge pixels refined x{r['edge_refine']}", flush=True)
        for v in r["refine_variants"]:
            print(f"    edge refine x{v['edge_refine']}: {v['seconds'] * 1e3:.2f} ms, MSE {v['mse']:.3e}, "
                  f"{v['edge_pixels']} edge pixels", flush=True)
        for v in r["grid_variants"]:
            how = (f" neighbours, {v['refine']}^2 msaa" if v.get("msaa") else "") + (", plain LTC" if v.get("ratio") == 0 else "")
            print(f"    {v['ltc_grid']}x{v['ltc_grid']} grid{how}: {v['seconds'] * 1e3:.2f} ms, MSE {v['mse']:.3e} | PT "
                  f"{v['pt_spp']} spp MSE {v['pt_mse']:.3e} | ratio {v['mse_ratio_pt_over_ltc']:.1f}", flush=True)
    fr = frame(device, fw, fh, reps, (4, 16, 64)) if "frame" in args.sections else {"median_seconds": {}, "counters": None}
    for k, v in fr["median_seconds"].items():
        print(f"frame {fw}x{fh} {k:32s} {v * 1e3:9.2f} ms")
    for k, v in fr.get("stage_seconds", {}).items():
        print(f"frame stage {k:26s} {v * 1e3:9.2f} ms")
    print("counters:", fr["counters"])
    path = save(f"ltc_shadow_{device.replace(':', '')}{'_' + args.tag if args.tag else ''}", {**provenance(device), "equal_time": eq, "frame": fr,
                                                          "wall_seconds": time.perf_counter() - t0})
    print("wrote", path)


if __name__ == "__main__":
    main()
