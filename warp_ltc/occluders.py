"""Occluders for analytic visibility: convex parts (from the load-time convex decomposition)
merged into one MeshEdges, a wp.Bvh over the parts' bounds, and where each part's silhouette
loop starts.

All parts share one set of adjacency arrays, with per-part ranges, so that a kernel takes one
struct however many parts there are; silhouette_next (silhouette.py) already works on the merged
arrays since its CSR indices are global. Part p owns edges [edge_start[p], edge_start[p+1]) and
vertices [vert_start[p], vert_start[p+1]).
"""

from __future__ import annotations

import numpy as np
import warp as wp

from .polygon import Polygon
from .silhouette import MeshEdges, build_mesh_edges, silhouette_start

LOOP_OK = 0
LOOP_EMPTY = 1  # no silhouette: the point is inside the part or on its surface facing away
LOOP_OVERFLOW = 2  # more vertices than the loop's storage holds (mesh lights: polygon.CAPACITY)
LOOP_BROKEN = 3  # the walk did not close (non-convex part, or the point on an edge's line)

# The stages of the visibility work, as KT et al. 2021 break down its cost. Runs that stop
# early (OccluderData.stages) give wrong images: they only time the stages before the cut.
STAGE_CULL, STAGE_SILHOUETTES, STAGE_DIFFERENCE, STAGE_ALL = (wp.constant(i) for i in (1, 2, 3, 4))
STAGE_NAMES = {STAGE_CULL: "culling", STAGE_SILHOUETTES: "silhouettes", STAGE_DIFFERENCE: "set_difference",
               STAGE_ALL: "integration"}


@wp.struct
class OccluderData:
    bvh: wp.uint64  # over part bounds; item index = part index
    edges: MeshEdges  # all parts merged
    edge_start: wp.array[int]  # num_parts + 1
    vert_start: wp.array[int]  # num_parts + 1
    lower: wp.array[wp.vec3]  # part bounds (the same as the BVH's)
    upper: wp.array[wp.vec3]
    num_parts: int
    max_loop_edges: int  # 0: silhouettes of any length; N: longer ones take the caller's fallback
    stages: int  # the last visibility stage run (STAGE_*; STAGE_ALL but when timing the stages)


@wp.struct
class PartLoop:
    poly: Polygon  # silhouette vertices minus the point, in front-face (positive) winding
    status: int  # LOOP_*


@wp.func
def part_loop_first(occ: OccluderData, part: int, x: wp.vec3) -> int:
    """A vertex on the silhouette loop of convex part `part` seen from x, or -1 when none of its
    edges is on the silhouette (LOOP_EMPTY). Walk on with silhouette_next: the analytic
    visibility streams the loop edge by edge, so its length is bounded by no polygon."""
    m = occ.edges
    for e in range(occ.edge_start[part], occ.edge_start[part + 1]):
        v = silhouette_start(m, e, x)
        if v >= 0:
            return v
    return -1


@wp.func
def inside_part(occ: OccluderData, part: int, x: wp.vec3) -> bool:
    """x strictly inside the part, by more than 1e-5 of its size: every light is hidden. (On
    the surface, as a receiver is on its own mesh, the part hides nothing above the horizon.)"""
    m = occ.edges
    tol = 1.0e-5 * wp.length(occ.upper[part] - occ.lower[part])
    e0 = occ.edge_start[part]
    e1 = occ.edge_start[part + 1]
    for e in range(e0, e1):  # every face of a closed mesh borders an edge of the part
        for s in range(2):
            fi = m.edge_faces[e][s]
            if fi < 0:
                return False
            nf = m.face_normal[fi]
            if wp.dot(nf, x) - m.face_offset[fi] > -tol * wp.length(nf):
                return False
    return True


class Occluders:
    """Host owner of the device arrays and the BVH (keep it alive while kernels use `data`)."""

    def __init__(self, parts, device=None, max_loop_edges: int = 0, stages: int = STAGE_ALL):
        """parts: iterable of (points (V, 3), triangles (T, 3)) convex meshes, counter-clockwise
        seen from outside. An empty list gives a valid structure that culls everything.
        max_loop_edges > 0 sends pairs whose occluder silhouette is longer to the fallback:
        exact long loops (a finely tessellated sphere) can cost more than shadow rays. stages < 4
        stops the visibility work after that stage (STAGE_*), to time the stages."""
        if stages not in STAGE_NAMES:
            raise ValueError(f"Occluders: stages must be one of {sorted(STAGE_NAMES)}, got {stages!r}")
        parts = [(np.asarray(p, np.float32), np.asarray(t, np.int32)) for p, t in parts]
        self.device = wp.get_device(device)
        self.num_parts = len(parts)
        pts, tris, ev, ef, vs, ve, fn, fo = [], [], [], [], [], [], [], []
        e_start, v_start = [0], [0]
        nv = ne = nve = nt = 0
        topo = {}  # adjacency depends on the triangles only: build it once per topology
        for p, t in parts:
            key = (len(p), t.tobytes())
            if key not in topo:
                me = build_mesh_edges(p, t, device="cpu")
                topo[key] = {k: getattr(me, k).numpy() for k in ("edge_verts", "edge_faces", "vert_edge_start",
                                                                 "vert_edges")}
            a = dict(topo[key])
            fa, fb, fc = p[t[:, 0]], p[t[:, 1]], p[t[:, 2]]
            a["face_normal"] = np.cross(fb - fa, fc - fa)
            a["face_offset"] = np.sum(a["face_normal"] * fa, 1)
            pts.append(p)
            tris.append(t + nv)
            ev.append(a["edge_verts"] + nv)
            faces = a["edge_faces"].copy()
            faces[faces >= 0] += nt
            ef.append(faces)
            vs.append(a["vert_edge_start"][:-1] + nve)
            ve.append(a["vert_edges"] + ne)
            fn.append(a["face_normal"])
            fo.append(a["face_offset"])
            nv, ne, nt, nve = nv + len(p), ne + len(a["edge_verts"]), nt + len(t), nve + len(a["vert_edges"])
            e_start.append(ne)
            v_start.append(nv)
        cat = lambda xs, shape, dt: np.concatenate(xs).astype(dt) if xs else np.zeros(shape, dt)
        vs.append(np.array([nve]))
        m = MeshEdges()
        arr = lambda x, dt: wp.array(np.ascontiguousarray(x), dtype=dt, device=self.device)
        m.points = arr(cat(pts, (0, 3), np.float32), wp.vec3)
        m.triangles = arr(cat(tris, (0, 3), np.int32), wp.vec3i)
        m.face_normal = arr(cat(fn, (0, 3), np.float32), wp.vec3)
        m.face_offset = arr(cat(fo, (0,), np.float32), float)
        m.edge_verts = arr(cat(ev, (0, 2), np.int32), wp.vec2i)
        m.edge_faces = arr(cat(ef, (0, 2), np.int32), wp.vec2i)
        m.vert_edge_start = arr(cat(vs, (1,), np.int32), int)
        m.vert_edges = arr(cat(ve, (0,), np.int32), int)
        if parts:
            lo = np.stack([p.min(0) for p, _ in parts]).astype(np.float32)
            hi = np.stack([p.max(0) for p, _ in parts]).astype(np.float32)
        else:  # wp.Bvh needs one item: a far-away empty box that nothing queries
            lo = hi = np.full((1, 3), 3.0e38, np.float32)
        self.lower, self.upper = arr(lo, wp.vec3), arr(hi, wp.vec3)
        self.bvh = wp.Bvh(self.lower, self.upper)
        d = OccluderData()
        d.bvh = self.bvh.id
        d.edges = m
        d.edge_start = arr(np.array(e_start, np.int32), int)
        d.vert_start = arr(np.array(v_start, np.int32), int)
        d.lower, d.upper = self.lower, self.upper
        d.num_parts = self.num_parts
        d.max_loop_edges = int(max_loop_edges)
        d.stages = int(stages)
        self.data = d
        self.edges = m  # keep the arrays referenced
