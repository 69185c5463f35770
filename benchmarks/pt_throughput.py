"""Reference-PT throughput (rays/s, samples/s) on the default scene and on a 100k-triangle
variant. Compilation and BVH build are excluded; each figure is the median of repetitions.

    python -m benchmarks.pt_throughput --device cuda:0 --resolution 1920 1080 --spp 16
"""

from __future__ import annotations

import argparse

import numpy as np
import warp as wp

import usd_scenes
from usd_scenes.device import upload
from usd_scenes.scene import Mesh
from warp_ltc import reference

from .common import median_time, provenance, save


def uv_sphere(center, radius, rings: int, segments: int) -> Mesh:
    """A closed triangle sphere with 2 * rings * segments triangles (poles degenerate)."""
    th = np.linspace(0, np.pi, rings + 1)
    ph = np.linspace(0, 2 * np.pi, segments, endpoint=False)
    t, p = np.meshgrid(th, ph, indexing="ij")
    pts = np.stack([np.sin(t) * np.cos(p), np.cos(t), np.sin(t) * np.sin(p)], -1).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(rings), np.arange(segments), indexing="ij")
    a, b = i * segments + j, i * segments + (j + 1) % segments
    c, d = a + segments, b + segments
    tris = np.concatenate([np.stack([a, b, c], -1), np.stack([b, d, c], -1)]).reshape(-1, 3)
    return Mesh("/bench/sphere", (np.asarray(center) + radius * pts).astype(np.float32), tris.astype(np.int32))


def dense_scene(min_triangles: int):
    """The default scene plus a finely tessellated sphere resting on the floor behind the two
    objects, lit like them. (Until 2026-12-13 the sphere had radius 2.4 about the scene centre:
    it hid the objects and left the lights just outside its surface, so only 3 % of its hits
    cast a shadow ray.)"""
    scene = usd_scenes.load(usd_scenes.default_scene_path())
    need = max(min_triangles - scene.triangle_count, 0)
    rings = int(np.ceil(np.sqrt(need / 4)))
    scene.meshes.append(uv_sphere([0.0, 0.6, -1.2], 0.6, rings, 2 * rings))
    return scene


def measure(scene, device, w, h, spp, max_depth, reps, bvh=None, leaf=None):
    dscene = upload(scene, device, bvh, leaf)
    wp.load_module(reference.pt_kernel().module, device=device)
    reference.render_pt(dscene, scene.camera, w, h, spp=1, max_depth=max_depth, progress=False)  # warm-up
    stats = {}

    def run():
        _, s = reference.render_pt(dscene, scene.camera, w, h, spp=spp, max_depth=max_depth, progress=False)
        stats.update(s)
        return s["seconds"]

    med, times = median_time(run, reps)
    return {
        "triangles": scene.triangle_count, "max_depth": max_depth, "spp": spp, "resolution": [w, h],
        "median_seconds": med, "times": times, "rays_per_frame": stats["rays"],
        "rays_per_second": stats["rays"] / med, "samples_per_second": w * h * spp / med,
        "rays_by_kind": stats["rays_by_kind"],
        "camera_shadow_rays_per_second": (stats["rays_by_kind"]["camera"] + stats["rays_by_kind"]["shadow"]) / med,
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--device", default=None)
    ap.add_argument("--resolution", type=int, nargs=2, default=(1920, 1080))
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--triangles", type=int, default=100_000)
    ap.add_argument("--bvh", nargs="*", default=["sah:4"], help="BVH builds to compare, CONSTRUCTOR:LEAF_SIZE (e.g. sah:1 lbvh:4)")
    args = ap.parse_args()
    device = str(wp.get_device(args.device))
    w, h = args.resolution
    rows = []
    for label, scene in [("default", usd_scenes.load(usd_scenes.default_scene_path())), ("dense", dense_scene(args.triangles))]:
        for depth, build in [(d, b) for d in (1, 8) for b in args.bvh]:
            bvh, leaf = build.split(":")
            r = measure(scene, device, w, h, args.spp, depth, args.reps, bvh, int(leaf))
            r["scene"], r["bvh"] = label, build
            rows.append(r)
            print(f"{label:8s} {build:7s} {r['triangles']:7d} tris depth {depth}: {r['median_seconds']*1e3:9.2f} ms/frame  "
                  f"{r['rays_per_second']/1e9:7.3f} G rays/s ({r['camera_shadow_rays_per_second']/1e9:.3f} G camera + shadow)  "
                  f"{r['samples_per_second']/1e6:8.2f} M samples/s", flush=True)
    path = save(f"pt_throughput_{device.replace(':', '')}", {**provenance(device), "rows": rows})
    print("wrote", path)


if __name__ == "__main__":
    main()
