"""LTC shading throughput: light-pixel evaluations per second through the full `ltc` kernel
(camera ray, closest hit, every light's diffuse + specular), for rect, disk, sphere and mesh
lights, iso and aniso, plus the frame time of a 16-rect-light frame. Compilation, tables and
BVH build are excluded; each figure is the median of repetitions.

A floor fills the frame (every pixel is a hit) under a 4 x 4 grid of lights, all above every
point's horizon, so every light-pixel pair is integrated. evaluations/s = W H N / seconds.

    python -m benchmarks.ltc_throughput --device cuda:0 --resolution 1920 1080 [--lights rect] [--tag T]

--lights keeps some of the rows (rect, disk, sphere, mesh, mesh_triangles), for sweeps of the
kernel options (warp_ltc.occupancy's environment variables) that compile each variant once.
"""

from __future__ import annotations

import argparse

import numpy as np
import warp as wp

from usd_scenes.device import upload
from usd_scenes.scene import Camera, Light, LightKind, Material, Mesh, Scene
from warp_ltc import occupancy, shade, shade_data

from .common import median_time, provenance, save

LIGHT_ROWS = ["rect", "disk", "sphere", "mesh", "mesh_triangles"]
DOWN = np.array([[1.0, 0, 0], [0, 0, 1], [0, -1, 0]])  # local -Z -> world -Y


def cube(center, half) -> Mesh:
    c = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], np.float32) * half + center
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    tris = [t for a, b, c_, d in quads for t in ((a, b, c_), (a, c_, d))]
    return Mesh("/bench/cube", c, np.asarray(tris, np.int32))


def bench_scene(kind: str, n_side: int, aniso: bool) -> Scene:
    pts = np.array([[-50, 0, 50], [50, 0, 50], [50, 0, -50], [-50, 0, -50]], np.float32)
    meshes = [Mesh("/bench/floor", pts, np.array([[0, 1, 2], [0, 2, 3]], np.int32), material=0)]
    ax, ay = (0.4, 0.1) if aniso else (0.3, 0.3)
    mat = Material("/bench/m", diffuse=(0.5, 0.5, 0.5), f0=(0.04, 0.04, 0.04), alpha_x=ax, alpha_y=ay)
    lights = []
    for i in range(n_side * n_side):
        p = np.array([(i % n_side - (n_side - 1) / 2) * 1.5, 2.0, (i // n_side - (n_side - 1) / 2) * 1.5])
        xf = np.eye(4)
        xf[:3, :3], xf[:3, 3] = DOWN, p
        if kind == "mesh":
            meshes.append(cube(p, 0.25))
            meshes[-1].light = len(lights)
            lights.append(Light(f"/bench/l{i}", LightKind.MESH, (2.0,) * 3, np.eye(4), mesh=len(meshes) - 1))
        else:
            k = {"rect": LightKind.RECT, "disk": LightKind.DISK, "sphere": LightKind.SPHERE}[kind]
            lights.append(Light(f"/bench/l{i}", k, (2.0,) * 3, xf, width=0.8, height=0.5, radius=0.3))
    cam = np.eye(4)
    cam[:3, :3], cam[:3, 3] = DOWN, (0.0, 8.0, 0.0)  # looking straight down (-Y), +X right
    return Scene(f"bench_{kind}", meshes, lights, [mat], camera=Camera(xform=cam, focal_length=20.0))


def measure(kind, aniso, device, w, h, n_side, reps, triangles=False, ratio=1):
    scene = bench_scene(kind, n_side, aniso)
    dscene = upload(scene, device)
    ltc = shade_data.build(scene, dscene, force_triangles=triangles)
    ltc.data.ratio = ratio
    tabs = shade.load_tables(device, aniso)
    shade.render_ltc(dscene, ltc, tabs, scene.camera, w, h)  # compile + warm-up

    def run():
        return shade.render_ltc(dscene, ltc, tabs, scene.camera, w, h)[1]["seconds"]

    med, times = median_time(run, reps)
    n = len(scene.lights)
    return {"light": kind + ("_triangles" if triangles else ""), "aniso": aniso, "ltc_ratio": bool(ratio), "lights": n,
            "resolution": [w, h],
            "median_seconds": med, "times": times, "evaluations_per_second": w * h * n / med}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--device", default=None)
    ap.add_argument("--resolution", type=int, nargs=2, default=None, help="default 1920 1080 on CUDA, 96 54 on CPU")
    ap.add_argument("--reps", type=int, default=None)
    ap.add_argument("--lights", nargs="+", choices=LIGHT_ROWS, default=LIGHT_ROWS)
    ap.add_argument("--tag", default="", help="appended to the record's name")
    args = ap.parse_args()
    wp.config.log_level = wp.LOG_WARNING
    device = str(wp.get_device(args.device))
    cuda = device.startswith("cuda")
    w, h = args.resolution or ((1920, 1080) if cuda else (96, 54))
    reps = args.reps or (20 if cuda else 3)
    rows = []
    for aniso in (False, True):
        if aniso and not shade.aniso_table_available():
            print("aniso: skipped, no anisotropic LTC table")
            continue
        for row in args.lights:
            kind, tri = row.removesuffix("_triangles"), row.endswith("_triangles")
            for on in (1, 0):  # with ltc_ratio (the default), then the plain LTC, interleaved
                r = measure(kind, aniso, device, w, h, 4, reps, tri, on)
                rows.append(r)
                print(f"{r['light']:15s} {'aniso' if aniso else 'iso  '} {'ratio' if on else 'plain'} {r['lights']} lights "
                      f"{w}x{h}: {r['median_seconds'] * 1e3:9.3f} ms  {r['evaluations_per_second'] / 1e9:8.4f} G evals/s",
                      flush=True)
    iso = {r["light"]: r for r in rows if not r["aniso"] and r["ltc_ratio"]}
    ratio = {r["light"]: r["median_seconds"] / iso[r["light"]]["median_seconds"] for r in rows if r["aniso"] and r["ltc_ratio"]}
    cost = {("aniso_" if r["aniso"] else "iso_") + r["light"]: q["median_seconds"] / r["median_seconds"]
            for r, q in zip(rows[1::2], rows[0::2])}  # ltc_ratio's cost: with / without
    # The 16-rect 1080p frame is the rect row at 1920x1080 (CPU runs at a small size skip it).
    frame = iso["rect"] if (w, h) == (1920, 1080) and "rect" in iso else None
    if frame:
        plain = next(r for r in rows if r["light"] == "rect" and not r["aniso"] and not r["ltc_ratio"])
        print(f"1920x1080, 16 rect lights, camera rays included: {frame['median_seconds'] * 1e3:.3f} ms "
              f"({plain['median_seconds'] * 1e3:.3f} ms without ltc_ratio)")
    print(f"aniso/iso cost: {ratio}")
    print(f"ltc_ratio cost (with / without): {cost}")
    rec = {**provenance(device), "kernel_options": occupancy.kernel_options("ltc"), "rows": rows, "aniso_over_iso": ratio,
           "ltc_ratio_cost": cost, "frame_1080p_16_rects": frame}
    path = save(f"ltc_throughput_{device.replace(':', '')}{'_' + args.tag if args.tag else ''}", rec)
    print("wrote", path)


if __name__ == "__main__":
    main()
