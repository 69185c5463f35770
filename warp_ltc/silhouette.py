"""Silhouette loops of convex triangle meshes seen from a point, for mesh lights.

Seen from outside, a convex mesh shows exactly its front-facing triangles, and they do not
overlap, so integrating them equals integrating the boundary of their union: the silhouette
loop, made of the edges whose two faces disagree on facing the point. The loop is walked in the
winding of its front faces, which (outward normals, counter-clockwise triangles) is the positive
winding of polygon.py. One loop of S edges replaces ~T/2 triangles of 3 edges each.

Host side, build_mesh_edges makes the flat adjacency arrays once per mesh; kernels then walk the
loop with silhouette_loop (a Polygon, up to CAPACITY vertices) or integrate it vertex by vertex,
of any length, with silhouette_ltc_evaluate. Vertices are points minus the shading point.
"""

import numpy as np
import warp as wp

from .polygon import (
    Polygon, clipped_loop_begin, clipped_loop_edge, clipped_loop_end, ltc_evaluate, polygon_add,
    polygon_empty, polygon_triangle,
)


@wp.struct
class MeshEdges:
    points: wp.array[wp.vec3]
    triangles: wp.array[wp.vec3i]
    face_normal: wp.array[wp.vec3]  # (b - a) x (c - a), outward for counter-clockwise faces
    face_offset: wp.array[float]  # face_normal . a
    edge_verts: wp.array[wp.vec2i]  # (a, b): a -> b in the winding of edge_faces[e][0]
    edge_faces: wp.array[wp.vec2i]  # the faces on either side; -1 where the mesh is open
    vert_edge_start: wp.array[int]  # CSR: edges at vertex v are vert_edges[start[v]:start[v+1]]
    vert_edges: wp.array[int]


def build_mesh_edges(points, triangles, device=None) -> MeshEdges:
    """Edge -> face adjacency of a mesh whose triangles wind consistently, as flat arrays."""
    pts = np.asarray(points, np.float32)
    tri = np.asarray(triangles, np.int32)
    half = np.stack([tri, np.roll(tri, -1, axis=1)], -1).reshape(-1, 2)  # directed, 3 per face
    face = np.repeat(np.arange(len(tri), dtype=np.int32), 3)
    key = np.sort(half, axis=1)
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.ravel()
    edges = half[first]
    faces = np.full((len(first), 2), -1, np.int32)
    faces[:, 0] = face[first]
    twin = np.arange(len(half)) != first[inverse]  # the other half-edge of each edge
    if np.bincount(inverse, minlength=len(first)).max() > 2:
        raise ValueError("non-manifold mesh: an edge has more than two faces")
    faces[inverse[twin], 1] = face[twin]
    if np.any(half[twin] != edges[inverse[twin]][:, ::-1]):
        raise ValueError("inconsistent winding: two faces traverse an edge the same way")
    ends = edges.ravel()
    order = np.argsort(ends, kind="stable")
    start = np.concatenate([[0], np.cumsum(np.bincount(ends, minlength=len(pts)))]).astype(np.int32)
    a, b, c = pts[tri[:, 0]], pts[tri[:, 1]], pts[tri[:, 2]]
    n = np.cross(b - a, c - a)
    m = MeshEdges()
    arr = lambda x, dt: wp.array(np.ascontiguousarray(x), dtype=dt, device=device)
    m.points, m.triangles = arr(pts, wp.vec3), arr(tri, wp.vec3i)
    m.face_normal, m.face_offset = arr(n, wp.vec3), arr(np.sum(n * a, 1), float)
    m.edge_verts, m.edge_faces = arr(edges, wp.vec2i), arr(faces, wp.vec2i)
    m.vert_edge_start, m.vert_edges = arr(start, int), arr((order // 2).astype(np.int32), int)
    return m


@wp.func
def faces_point(m: MeshEdges, f: int, x: wp.vec3) -> bool:
    if f < 0:
        return False  # an open side counts as facing away
    return wp.dot(m.face_normal[f], x) > m.face_offset[f]


@wp.func
def silhouette_start(m: MeshEdges, e: int, x: wp.vec3) -> int:
    """The vertex where silhouette edge e starts when walked in its front face's winding, or -1
    if e is not on the silhouette."""
    f = m.edge_faces[e]
    front0 = faces_point(m, f[0], x)
    if front0 == faces_point(m, f[1], x):
        return -1
    if front0:
        return m.edge_verts[e][0]
    return m.edge_verts[e][1]


@wp.func
def silhouette_next(m: MeshEdges, v: int, x: wp.vec3) -> int:
    """The vertex after v on the loop (the far end of the silhouette edge leaving v), or -1."""
    for i in range(m.vert_edge_start[v], m.vert_edge_start[v + 1]):
        e = m.vert_edges[i]
        if silhouette_start(m, e, x) == v:
            ev = m.edge_verts[e]
            return ev[0] + ev[1] - v
    return -1


@wp.func
def silhouette_first(m: MeshEdges, x: wp.vec3) -> int:
    """A vertex on the silhouette loop (the start of its first edge), or -1 if there is none."""
    for e in range(m.edge_verts.shape[0]):
        v = silhouette_start(m, e, x)
        if v >= 0:
            return v
    return -1


@wp.func
def silhouette_loop(m: MeshEdges, x: wp.vec3) -> Polygon:
    """The silhouette loop of a convex mesh seen from point x, relative to x. Loops longer than
    CAPACITY are cut short: use silhouette_ltc_evaluate for those."""
    p = polygon_empty()
    v0 = silhouette_first(m, x)
    v = v0
    for i in range(m.edge_verts.shape[0]):  # bounded walk, in case of a broken loop
        if v < 0 or (i > 0 and v == v0):
            break
        p = polygon_add(p, m.points[v] - x)
        v = silhouette_next(m, v, x)
    return p


@wp.func
def silhouette_ltc_evaluate(Minv: wp.mat33, m: MeshEdges, x: wp.vec3) -> float:
    """ltc_evaluate of the silhouette loop seen from x, streamed edge by edge (any length)."""
    acc = clipped_loop_begin()
    v0 = silhouette_first(m, x)
    if v0 < 0:
        return 0.0
    v = v0
    a = Minv * (m.points[v0] - x)
    for i in range(m.edge_verts.shape[0]):
        v = silhouette_next(m, v, x)
        if v < 0:
            return 0.0  # not a closed loop: the mesh is not convex from here
        b = Minv * (m.points[v] - x)
        acc = clipped_loop_edge(acc, a, b)
        a = b
        if v == v0:
            break
    return clipped_loop_end(acc)


@wp.func
def triangles_ltc_evaluate(Minv: wp.mat33, m: MeshEdges, x: wp.vec3) -> float:
    """The same light integrated triangle by triangle over its front faces (any mesh, no
    occlusion between faces): the reference for the loop, and the fallback for non-convex ones."""
    s = float(0.0)
    for f in range(m.triangles.shape[0]):
        if faces_point(m, f, x):
            t = m.triangles[f]
            s += ltc_evaluate(Minv, polygon_triangle(m.points[t[0]] - x, m.points[t[1]] - x, m.points[t[2]] - x))
    return s
