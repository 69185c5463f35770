"""Tests a set of triangles must pass to be one part for silhouette.py (host side, numpy).

silhouette_ltc_evaluate walks ONE loop: the boundary of the part's front faces seen from x, where
an open side counts as facing away. Sum over parts = sum over front triangles holds only if every
part's front set is, for every x, empty or a disk bounded by one simple loop. Convexity (every
vertex on or behind every face plane) is necessary but not enough for open parts: an L-prism's
outer walls and caps are convex, yet from a corner two walls face x without touching (two loops).
`loop_safe` proves the disk property with the polar dual (below); closed convex parts have it.

Dual argument. Group coplanar triangles into facets g (plane n_g.y = c_g, unit n_g) and take a
centre o strictly behind every plane. x faces g iff d_g.(x - o) > 1, with d_g = n_g / (c_g - n_g.o):
the front facets are the dual points in an open half-space, the back ones those in the closed
complement. Vertices of a polytope in a half-space are connected through its edges (walk uphill, as
the simplex method does), so if every edge of conv{d_g} joins facets that share a mesh edge, the
front and back sets are both edge-connected. Holes: with a connected back set, a front set with a
hole must contain every facet touching the open boundary while some facet is back; an LP per
interior facet rules that out. Fans: at an open-boundary vertex the fan's dual points span a face
of conv{d_g} whose closing edge joins the fan's two ends, which share no edge, so the edge test
already forbids fans of three planes there (the only way a pinch could arise).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linprog
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import ConvexHull, QhullError


class MeshTopology:
    """Edge adjacency of a consistently wound manifold triangle mesh, with unit face planes."""

    def __init__(self, points: np.ndarray, triangles: np.ndarray):
        self.points = np.asarray(points, np.float64)
        self.triangles = np.asarray(triangles, np.int64)
        t = self.triangles
        half = np.stack([t, np.roll(t, -1, axis=1)], -1).reshape(-1, 2)
        key = np.sort(half, axis=1)
        uniq, inverse, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
        inverse = inverse.ravel()
        if counts.max(initial=0) > 2:
            raise ValueError("non-manifold mesh: an edge has more than two faces")
        dup = np.unique(half, axis=0, return_counts=True)[1]
        if dup.max(initial=0) > 1:
            raise ValueError("inconsistent winding: two faces traverse an edge the same way")
        self.edges = uniq  # (E, 2) vertex pairs, sorted
        self.face_edges = inverse.reshape(-1, 3)  # (T, 3) edge ids
        self.edge_faces = np.full((len(uniq), 2), -1, np.int64)
        order = np.argsort(inverse, kind="stable")
        slot = np.zeros(len(half), np.int64)
        slot[order[1:]] = (inverse[order[1:]] == inverse[order[:-1]]).astype(np.int64)
        self.edge_faces[inverse, slot] = np.repeat(np.arange(len(t)), 3)
        a, b, c = (self.points[t[:, i]] for i in range(3))
        n = np.cross(b - a, c - a)
        self.area2 = np.linalg.norm(n, axis=1)
        self.normal = n / np.maximum(self.area2, 1e-300)[:, None]
        self.offset = np.sum(self.normal * a, axis=1)
        lo, hi = self.points.min(0), self.points.max(0)
        self.size = float(np.linalg.norm(hi - lo)) if len(self.points) else 1.0

    def neighbours(self, f: int) -> np.ndarray:
        other = self.edge_faces[self.face_edges[f]]
        return np.sort(other[other != f])


def plane_violation(topo: MeshTopology, faces: np.ndarray) -> float:
    """Largest distance of a vertex of `faces` in front of the plane of one of them."""
    verts = np.unique(topo.triangles[faces])
    live = faces[topo.area2[faces] > 0]  # a degenerate face has no plane and is never front
    d = topo.points[verts] @ topo.normal[live].T - topo.offset[live]
    return float(d.max(initial=-np.inf))


def components(n: int, pairs: np.ndarray) -> tuple[int, np.ndarray]:
    g = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    return connected_components(g, directed=False)


def _local_edges(topo: MeshTopology, faces: np.ndarray):
    """Edges of the part: interior ones as local face pairs, and the open (boundary) ones."""
    local = np.full(len(topo.triangles), -1)
    local[faces] = np.arange(len(faces))
    ids = np.unique(topo.face_edges[faces])
    ef = topo.edge_faces[ids]
    lf = np.where(ef >= 0, local[np.maximum(ef, 0)], -1)
    inner = (lf[:, 0] >= 0) & (lf[:, 1] >= 0)
    return lf[inner], ids[~inner]


def is_disk_or_sphere(topo: MeshTopology, faces: np.ndarray) -> bool:
    """Edge-connected, and either closed with Euler characteristic 2 or bounded by one simple
    loop with characteristic 1."""
    inner, open_ids = _local_edges(topo, faces)
    if components(len(faces), inner)[0] != 1:
        return False
    chi = len(np.unique(topo.triangles[faces])) - len(inner) - len(open_ids) + len(faces)
    if len(open_ids) == 0:
        return chi == 2
    ends = topo.edges[open_ids]
    verts, deg = np.unique(ends, return_counts=True)
    if chi != 1 or np.any(deg != 2):
        return False
    remap = np.searchsorted(verts, ends)
    return components(len(verts), remap)[0] == 1


def facet_groups(topo: MeshTopology, faces: np.ndarray, tol: float) -> np.ndarray:
    """Group label per face: faces whose vertices all lie within tol of each other's plane."""
    n, off = topo.normal[faces], topo.offset[faces]
    vp = topo.points[topo.triangles[faces]]  # (F, 3, 3)
    dist = np.abs(np.einsum("gk,fvk->gfv", n, vp) - off[:, None, None]).max(-1)  # plane g, face f
    same = (dist <= tol) & (dist.T <= tol) & (n @ n.T > 0)
    return components(len(faces), np.argwhere(same))[1]


def _dual_edges(d: np.ndarray) -> set[tuple[int, int]] | None:
    """Edges of conv(d) (index pairs), or None if some point is not a vertex of it."""
    k = len(d)
    if k <= 2:
        return {(0, 1)} if k == 2 else set()
    c = d - d.mean(0)
    _, s, vt = np.linalg.svd(c)
    rank = int(np.sum(s > 1e-9 * s[0]))
    if rank == 1:
        return None  # three or more collinear points: the middle ones are not vertices
    try:
        hull = ConvexHull(c @ vt[:rank].T)
    except QhullError:
        return None
    if len(hull.vertices) != k:
        return None
    if rank == 2:
        return {tuple(sorted(map(int, e))) for e in hull.simplices}
    out = set()
    for i, (simplex, nbr) in enumerate(zip(hull.simplices, hull.neighbors)):
        for j in range(3):
            # a real edge separates two facets of different planes; qhull splits flat ones
            if abs(hull.equations[i, :3] @ hull.equations[nbr[j], :3] - 1.0) > 1e-9:
                out.add(tuple(sorted(int(v) for v in np.delete(simplex, j))))
    return out


def loop_safe(topo: MeshTopology, faces: np.ndarray, tol: float) -> bool:
    """True if, from every point, the front faces of `faces` form one disk with one simple
    boundary loop (or none), so that silhouette_ltc_evaluate integrates them exactly."""
    faces = np.asarray(faces)
    if plane_violation(topo, faces) > tol or not is_disk_or_sphere(topo, faces):
        return False
    inner, open_ids = _local_edges(topo, faces)
    if len(open_ids) == 0:
        return True  # closed and convex: the classical case silhouette.py was written for
    group = facet_groups(topo, faces, tol)
    k = group.max() + 1
    for g in range(k):  # a facet is seen whole or not at all, so it must be a disk itself
        if not is_disk_or_sphere(topo, faces[group == g]):
            return False
    if k == 1:
        return True
    adjacent = {tuple(sorted(p)) for p in group[inner].tolist() if p[0] != p[1]}
    rep = np.array([faces[group == g][np.argmax(topo.area2[faces[group == g]])] for g in range(k)])
    n, c = topo.normal[rep], topo.offset[rep]
    o = topo.points[np.unique(topo.triangles[faces])].mean(0)
    depth = c - n @ o  # > 0: o is strictly behind every plane of a non-flat convex part
    if depth.min() <= tol:
        return False
    edges = _dual_edges(topo.size * n / depth[:, None])
    if edges is None or not edges <= adjacent:
        return False
    return _no_ring(topo, faces, group, n, c, o, open_ids, tol)


def _no_ring(topo, faces, group, n, c, o, open_ids, tol) -> bool:
    """No point faces every facet touching the open boundary while some other facet is back."""
    rim_verts = np.unique(topo.edges[open_ids])
    rim = np.unique(group[np.isin(topo.triangles[faces], rim_verts).any(1)])
    inside = np.setdiff1d(np.arange(len(n)), rim)
    box = 1e4 * topo.size
    bounds = [(o[i] - box, o[i] + box) for i in range(3)] + [(None, topo.size)]
    for g in inside:
        # variables (x, s): maximise s with n_r.x - c_r >= s on the rim and n_g.x <= c_g
        a = np.vstack([np.hstack([-n[rim], np.ones((len(rim), 1))]), np.append(n[g], 0.0)])
        b = np.append(-c[rim], c[g])
        res = linprog(np.array([0, 0, 0, -1.0]), A_ub=a, b_ub=b, bounds=bounds, method="highs")
        if res.status == 0 and -res.fun > tol:
            return False
    return True
