"""Occluders for `ltc-shadow`, built at render time from the Scene (device.py stays generic).

Who occludes whom, matching the reference path tracer's shadow rays (which test every mesh
triangle and no analytic light):
- every mesh is an occluder, including the camera-visible receivers (a floor point is never
  shadowed by the floor it lies on: the floor is edge-on from there);
- a mesh light shadows the other lights but never itself: its light uses an occluder set
  without its own parts (one extra set per mesh light, shared parts built once);
- analytic lights (rect, disk, sphere, cylinder) are not geometry and shadow nothing.

Parts per mesh (convex_decomposition.py): a closed mesh casts the union of its parts' front-set
silhouettes. An open mesh blocks rays from both sides, so it gets the parts of the mesh and of
the mesh with its winding reversed: together their front sets are every triangle. Decomposition
is skipped for meshes over DECOMPOSE_MAX_TRIS triangles (it is greedy, superlinear) and gives up
past max_parts; both fall back to per-triangle parts: one-sided triangles for closed meshes,
two-sided slivers (the triangle in both windings, one part) for open ones.

A convex part's silhouette may be as long as it has vertices (a UV sphere's is): visibility.py
walks it edge by edge into its half-plane buffer, so whole parts of any size stay exact.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import warp as wp

from usd_scenes.scene import LightKind, Scene
from .convex_decomposition import convex_parts
from .occluders import STAGE_ALL, OccluderData, Occluders
from .shade_data import weld

DECOMPOSE_MAX_TRIS = 4096  # beyond this, per-triangle parts (decomposition time grows ~T^2)
NO_CULL_HALF = 1.0e18  # part boxes of the no-cull BVH: every query returns every part


@wp.struct
class ShadowData:
    sets: wp.array[OccluderData]  # occluder sets
    light_set: wp.array[int]  # per light: index into sets
    rays: int  # visibility "rays:N": N; 0 for analytic visibility
    fallback_rays: int  # shadow rays per pixel-light pair where the analytic path flags
    cull: int  # 0: no light-level skip, and a BVH that returns every part (benchmarks)
    seed: int


@dataclass
class MeshParts:
    parts: list  # (points, triangles) convex parts
    method: str  # "whole", "decomposed" or "per_triangle"
    closed: bool
    seconds: float


@dataclass
class ShadowScene:
    data: ShadowData
    keep: list = field(default_factory=list)  # Occluders objects referenced by data
    stats: dict = field(default_factory=dict)


def _closed(tri: np.ndarray) -> bool:
    e = np.sort(np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]]), axis=1)
    _, counts = np.unique(e, axis=0, return_counts=True)
    return bool(len(counts) and np.all(counts == 2))


def _per_triangle(pts: np.ndarray, tri: np.ndarray, closed: bool) -> list:
    one = np.array([[0, 1, 2]], np.int32)
    both = np.array([[0, 1, 2], [0, 2, 1]], np.int32)
    return [(pts[t], one if closed else both) for t in tri]


def mesh_parts(points: np.ndarray, triangles: np.ndarray, max_parts: int | None = None,
               decompose: bool = True) -> MeshParts:
    """Convex occluder parts of one world-space mesh (see the module doc)."""
    t0 = time.perf_counter()
    pts, tri = weld(points, triangles)
    closed = _closed(tri)
    if len(tri) == 0:
        return MeshParts([], "whole", closed, 0.0)
    max_parts = max_parts if max_parts is not None else max(16, len(tri) // 2)
    if decompose and len(tri) <= DECOMPOSE_MAX_TRIS:
        try:
            windings = [tri] if closed else [tri, tri[:, ::-1].copy()]
            parts = [(p.points, p.triangles) for w in windings for p in convex_parts(pts, w, max_parts=max_parts)]
            method = "whole" if len(parts) == len(windings) else "decomposed"
            return MeshParts(parts, method, closed, time.perf_counter() - t0)
        except ValueError:  # non-manifold, inconsistent winding, or too many parts
            pass
    return MeshParts(_per_triangle(pts, tri, closed), "per_triangle", closed, time.perf_counter() - t0)


def with_seed(shd: ShadowScene, seed: int) -> ShadowScene:
    """The same occluders with another seed for the shadow-ray fallback (a new struct: the
    cached ShadowScene stays as built)."""
    d = ShadowData()
    d.sets, d.light_set = shd.data.sets, shd.data.light_set
    d.rays, d.fallback_rays, d.cull, d.seed = shd.data.rays, shd.data.fallback_rays, shd.data.cull, int(seed)
    return ShadowScene(d, keep=shd.keep, stats=shd.stats)


def _no_cull_bvh(occ: Occluders) -> wp.Bvh:
    n = max(occ.num_parts, 1)
    lo = wp.array(np.full((n, 3), -NO_CULL_HALF, np.float32), dtype=wp.vec3, device=occ.device)
    hi = wp.array(np.full((n, 3), NO_CULL_HALF, np.float32), dtype=wp.vec3, device=occ.device)
    return wp.Bvh(lo, hi)


def build(scene: Scene, device, rays: int = 0, fallback_rays: int = 64, cull: bool = True, seed: int = 0,
          decompose: bool = True, max_loop_edges: int = 0, stages: int = STAGE_ALL) -> ShadowScene:
    """Occluder sets for `scene` on `device` (see the module doc). decompose=False forces
    per-triangle parts everywhere (to measure what the decomposition saves); max_loop_edges
    (0: none) sends longer silhouettes to the shadow-ray fallback (Occluders); stages < 4 stops
    the visibility work early, to time its stages (occluders.STAGE_*; wrong images)."""
    per_mesh = [mesh_parts(m.points, m.triangles, decompose=decompose) for m in scene.meshes]
    emitting = {m.light for m in scene.meshes if m.light >= 0}
    own = [light.mesh if light.kind == LightKind.MESH else -1 for light in scene.lights]
    # Set 0: every mesh. Set 1 + j: every mesh but mesh light j's own.
    excluded = [-1] + [mi for mi in sorted({o for o in own if o >= 0})]
    occs, bvhs = [], []
    for ex in excluded:
        parts = [p for mi, mp in enumerate(per_mesh) if mi != ex for p in mp.parts]
        occ = Occluders(parts, device=device, max_loop_edges=max_loop_edges, stages=stages)
        if not cull:
            bvhs.append(_no_cull_bvh(occ))
            occ.data.bvh = bvhs[-1].id
        occs.append(occ)
    d = ShadowData()
    d.sets = wp.array([o.data for o in occs], dtype=OccluderData, device=device)
    d.light_set = wp.array(np.array([excluded.index(o) if o >= 0 else 0 for o in own] or [0], np.int32), dtype=int,
                           device=device)
    d.rays, d.fallback_rays, d.cull, d.seed = int(rays), int(fallback_rays), int(cull), int(seed)
    methods = [mp.method for mp in per_mesh]
    stats = {
        "occluder_parts": occs[0].num_parts, "occluder_sets": len(occs),
        "occluder_meshes": {k: methods.count(k) for k in sorted(set(methods))},
        "occluder_decompose_seconds": float(sum(mp.seconds for mp in per_mesh)),
        "emitting_meshes": len(emitting),
    }
    return ShadowScene(d, keep=occs + bvhs, stats=stats)
