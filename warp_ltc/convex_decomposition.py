"""Convex parts of non-convex mesh lights and occluders, made at load time (host side, numpy).

What a part is for. Without self-occlusion (as triangles_ltc_evaluate integrates), a mesh light
seen from x emits through its front triangles. The parts partition the triangles, so for every x

    sum over parts of (front triangles of the part) = front triangles of the whole mesh,

and each part is chosen so that its front set is one disk whose boundary silhouette_ltc_evaluate
walks: one loop per part instead of ~T/2 triangles. Self-occlusion of a non-convex light is NOT
removed by this (parts may hide each other); that is a visibility question, as for any occluder.
For a closed occluder seen from outside, every ray that hits it enters through a front triangle,
so its shadow is the union over parts of the parts' front-set silhouettes (issue 6).

Parts are convex surface patches: every vertex of a part lies on or behind the plane of each of
its triangles, within tol (default 1e-5 of the bounding-box diagonal: planes of float32 points
carry ~1e-7 relative error, so 1e-5 leaves margin and is far below any real feature). Convexity
alone does not make one loop for open patches (see convex_part_checks.py), so parts must also
pass loop_safe. Algorithm (deterministic, T = triangle count, parts <= T since one triangle is
always safe): (1) a connected component that is itself safe (a closed convex mesh) is one part;
(2) otherwise grow regions from the largest unassigned triangle, adding edge neighbours in index
order while the region stays safe; (3) merge adjacent parts, most shared edges first, while the
union stays safe.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .convex_part_checks import MeshTopology, components, loop_safe, plane_violation

REL_TOL = 1e-5


@dataclass
class ConvexPart:
    faces: np.ndarray  # (F,) indices into the original triangles
    points: np.ndarray  # (P, 3) float32, only the vertices the part uses
    triangles: np.ndarray  # (F, 3) int32 into points, original winding
    closed: bool  # no open edge: a whole convex mesh


def default_tol(points: np.ndarray) -> float:
    p = np.asarray(points, np.float64)
    return REL_TOL * float(np.linalg.norm(p.max(0) - p.min(0))) if len(p) else 0.0


def is_convex(points: np.ndarray, triangles: np.ndarray, tol: float | None = None) -> bool:
    """Every vertex used by the triangles lies on or behind every triangle's plane (within tol)."""
    topo = MeshTopology(points, triangles)
    tol = default_tol(points) if tol is None else tol
    return plane_violation(topo, np.arange(len(topo.triangles))) <= tol


def _part(topo: MeshTopology, faces: np.ndarray) -> ConvexPart:
    faces = np.sort(faces)
    verts, local = np.unique(topo.triangles[faces], return_inverse=True)
    tri = local.reshape(-1, 3).astype(np.int32)
    closed = bool(np.all(np.isin(topo.edge_faces[np.unique(topo.face_edges[faces])], faces)))
    return ConvexPart(faces, topo.points[verts].astype(np.float32), tri, closed)


def _grow(topo: MeshTopology, pool: np.ndarray, tol: float) -> list[np.ndarray]:
    """Greedy region growing over the faces in pool: a seed, then its neighbours while safe."""
    free = np.zeros(len(topo.triangles), bool)
    free[pool] = True
    regions = []
    by_size = pool[np.lexsort((pool, -topo.area2[pool]))]  # largest first, ties by index
    for seed in by_size:
        if not free[seed]:
            continue
        region, free[seed] = [seed], False
        frontier = sorted(f for f in topo.neighbours(seed) if free[f])
        while frontier:
            f = frontier.pop(0)
            if not free[f] or not loop_safe(topo, np.array(region + [f]), tol):
                continue
            region.append(f)
            free[f] = False
            frontier = sorted(set(frontier) | {g for g in topo.neighbours(f) if free[g]})
        regions.append(np.array(region))
    return regions


def _merge(topo: MeshTopology, regions: list[np.ndarray], tol: float) -> list[np.ndarray]:
    """Merge adjacent regions, most shared edges first, while the union is still safe."""
    while True:
        label = np.full(len(topo.triangles), -1)
        for i, r in enumerate(regions):
            label[r] = i
        ef = topo.edge_faces[(topo.edge_faces >= 0).all(1)]
        pair = np.sort(label[ef], axis=1)
        pair = pair[(pair[:, 0] != pair[:, 1]) & (pair[:, 0] >= 0)]
        if len(pair) == 0:
            return regions
        cand, shared = np.unique(pair, axis=0, return_counts=True)
        for k in np.lexsort((cand[:, 1], cand[:, 0], -shared)):
            i, j = cand[k]
            union = np.concatenate([regions[i], regions[j]])
            if loop_safe(topo, union, tol):
                regions = [r for n, r in enumerate(regions) if n not in (i, j)] + [union]
                break
        else:
            return regions


def convex_parts(points: np.ndarray, triangles: np.ndarray, tol: float | None = None,
                 max_parts: int | None = None) -> list[ConvexPart]:
    """Split a consistently wound manifold mesh into parts that silhouette_ltc_evaluate integrates
    exactly. Raises ValueError if more than max_parts result: the caller should then keep the
    per-triangle path, which is cheaper than many tiny loops."""
    topo = MeshTopology(points, triangles)
    tol = default_tol(points) if tol is None else tol
    inner = topo.edge_faces[(topo.edge_faces >= 0).all(1)]
    _, comp = components(len(topo.triangles), inner)
    regions = []
    for c in range(comp.max(initial=-1) + 1):
        pool = np.flatnonzero(comp == c)
        if loop_safe(topo, pool, tol):
            regions.append(pool)
        else:
            regions += _merge(topo, _grow(topo, pool, tol), tol)
    regions.sort(key=lambda r: int(r.min()))
    if max_parts is not None and len(regions) > max_parts:
        raise ValueError(f"{len(regions)} convex parts exceed max_parts={max_parts}")
    return [_part(topo, r) for r in regions]
