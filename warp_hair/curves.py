"""USD BasisCurves -> linear segments -> our BVH (radix_bvh's layout, built by ploc_bvh, packed
on the device as one CurveNode per internal node and two vec4 per segment), and ray-fibre hits
that return h.

Each segment is a capsule: a cylinder around p0-p1 whose radius is r0..r1 interpolated at the
ray's closest approach, closed by spheres of radius r0 and r1 at the ends. A hit
returns t (where the ray enters), the unit tangent (p0 -> p1, root to tip) and h, the signed
offset across the fibre in [-1, 1] in the convention of warp_hair.bsdf: h = dot(e, y) / r with
e the ray's closest-approach offset from the axis and y = normalize(tangent x d).

Rays are traversed in warp_hair.curve_traversal.
"""

import time
from dataclasses import dataclass, fields

import numpy as np
import warp as wp

from .ploc_bvh import build_ploc_tree
from .radix_bvh import build_radix_tree
from .tessellate import tessellate_curves


@wp.struct
class CurveNode:
    """An internal node of the fibres' tree, packed: both child boxes and the child ids in one
    record, so that a traversal step reads one contiguous 56 bytes instead of three arrays."""
    lo_l: wp.vec3
    hi_l: wp.vec3
    lo_r: wp.vec3
    hi_r: wp.vec3
    child: wp.vec2i


@wp.struct
class CurveGeometry:
    root: int  # the tree (warp_hair.radix_bvh layout, packed as CurveNode) over the segments, in its leaf order
    nodes: wp.array[CurveNode]
    a: wp.array[wp.vec4]  # segment start (xyz) and its radius (w), in leaf order
    b: wp.array[wp.vec4]  # segment end and its radius
    prim: wp.array[int]  # index of the Curves prim (material lookup)
    strand: wp.array[int]  # global strand index


@wp.struct
class CurveHit:
    seg: int  # -1 on a miss
    t: float
    h: float
    radius: float
    tangent: wp.vec3
    axis: wp.vec3  # closest axis point: where exit rays start
    prim: int
    strand: int


@wp.func
def ray_sphere_entry(o: wp.vec3, d: wp.vec3, c: wp.vec3, r: float) -> float:
    """Entry t of the unit-direction ray into the sphere, or 1e30 when missed or behind."""
    s = wp.dot(c - o, d)
    e = o + s * d - c
    q = r * r - wp.dot(e, e)
    if q < 0.0 or s - wp.sqrt(q) < 0.0:
        return 1.0e30
    return s - wp.sqrt(q)


@wp.func
def offset_h(e: wp.vec3, y: wp.vec3, r: float) -> float:
    """h = dot(e, y) / r; 0 when the ray runs along the fibre and y is undefined."""
    if wp.length_sq(y) < 1.0e-20:
        return 0.0
    return wp.clamp(wp.dot(e, wp.normalize(y)) / r, -1.0, 1.0)


@wp.func
def ray_segment(o: wp.vec3, d: wp.vec3, p0: wp.vec3, p1: wp.vec3, r0: float, r1: float) -> wp.vec4:
    """(t, h, u, r) of the unit-direction ray o + t d entering a capsule; t = -1 if missed.

    Capsule: the cylinder of radius r(u*) (u* the ray's closest approach to the axis, in [0, 1])
    between the end planes, and spheres r0, r1 at the ends. Entries are exact, so a segment cut
    into pieces of constant width has the same surface and the same t."""
    a = p1 - p0
    aa = wp.max(wp.dot(a, a), 1.0e-30)
    ad = wp.dot(a, d)
    w = o - p0
    den = aa - ad * ad  # |a x d|^2
    y = wp.cross(a, d)
    best = wp.vec4(1.0e30, 0.0, 0.0, r0)
    if den > 1.0e-10 * aa:
        u = (wp.dot(a, w) - wp.dot(d, w) * ad) / den  # closest approach of the two lines
        r = r0 + wp.clamp(u, 0.0, 1.0) * (r1 - r0)
        s = wp.dot(p0 + u * a - o, d)
        e = o + s * d - (p0 + u * a)
        e2 = wp.dot(e, e)
        rmax = wp.max(r0, r1)
        if e2 > rmax * rmax:
            # The lines pass farther apart than the thickest cross-section: the ray misses the
            # cylinder and both end spheres, whose points all lie within rmax of the axis line.
            # Most leaf tests end here, before the two sphere tests.
            return wp.vec4(-1.0, 0.0, 0.0, r0)
        if e2 < r * r:
            t = s - wp.sqrt((r * r - e2) * aa / den)  # depth over sin(ray, axis)
            ue = wp.dot(o + t * d - p0, a) / aa
            if t >= 0.0 and ue >= 0.0 and ue <= 1.0:
                best = wp.vec4(t, offset_h(e, y, r), ue, r)
    t0 = ray_sphere_entry(o, d, p0, r0)
    if t0 < best[0]:
        best = wp.vec4(t0, offset_h(o + wp.dot(p0 - o, d) * d - p0, y, r0), 0.0, r0)
    t1 = ray_sphere_entry(o, d, p1, r1)
    if t1 < best[0]:
        best = wp.vec4(t1, offset_h(o + wp.dot(p1 - o, d) * d - p1, y, r1), 1.0, r1)
    if best[0] >= 1.0e30:
        best[0] = -1.0
    return best


@wp.func
def segment_entry(g: CurveGeometry, s: int, o: wp.vec3, d: wp.vec3) -> wp.vec4:
    """ray_segment against segment s of the geometry (two 16-byte loads)."""
    a = g.a[s]
    b = g.b[s]
    return ray_segment(o, d, wp.vec3(a[0], a[1], a[2]), wp.vec3(b[0], b[1], b[2]), a[3], b[3])


@wp.kernel
def pack_nodes(child: wp.array[wp.vec2i], lo: wp.array[wp.vec3], hi: wp.array[wp.vec3], nodes: wp.array[CurveNode]):
    k = wp.tid()
    nd = CurveNode()
    nd.lo_l = lo[2 * k]
    nd.hi_l = hi[2 * k]
    nd.lo_r = lo[2 * k + 1]
    nd.hi_r = hi[2 * k + 1]
    nd.child = child[k]
    nodes[k] = nd


@dataclass
class Segments:
    """Host-side linear fibre segments (numpy)."""
    p0: np.ndarray  # (S, 3)
    p1: np.ndarray
    r0: np.ndarray  # (S,) radii
    r1: np.ndarray
    prim: np.ndarray  # (S,) int32
    strand: np.ndarray  # (S,) int32
    error_bound: np.ndarray  # (S,) bound on the distance to the true curve (0 for linear input)


def split_long_segments(seg: Segments, aspect: float = 2.0) -> Segments:
    """Cut segments whose axis-aligned box is fat: a piece of length l along unit direction d has
    box extents l |d_k| + 2 r, so keep l * (second largest |d_k|) <= aspect * 2 r. Splitting a
    diagonal segment in k shrinks the sum of its boxes' volumes ~k^2-fold, and overlap with it."""
    a = seg.p1 - seg.p0
    mid = np.sort(np.abs(a), axis=1)[:, 1]  # = length * second largest |d_k|
    rmax = np.maximum(np.maximum(seg.r0, seg.r1), 1e-12)
    k = np.clip(np.ceil(mid / (aspect * 2.0 * rmax)), 1, 64).astype(np.int64)
    idx = np.repeat(np.arange(len(k)), k)
    j = np.arange(len(idx)) - np.repeat(np.cumsum(k) - k, k)
    t0 = (j / k[idx])[:, None]
    t1 = ((j + 1) / k[idx])[:, None]
    lerp = lambda x, y, t: (x[idx] + (y[idx] - x[idx]) * (t[:, 0] if x.ndim == 1 else t)).astype(np.float32)
    return Segments(lerp(seg.p0, seg.p1, t0), lerp(seg.p0, seg.p1, t1), lerp(seg.r0, seg.r1, t0),
                    lerp(seg.r0, seg.r1, t1), seg.prim[idx], seg.strand[idx], seg.error_bound[idx])


def curves_to_segments(curves_list, max_error: float | None = None, rel_error: float = 0.5) -> Segments:
    """Tessellate usd_scenes.Curves prims into linear segments (see warp_hair.tessellate)."""
    parts, strand0 = [], 0
    for prim, c in enumerate(curves_list):
        p0, p1, r0, r1, strand, bound = tessellate_curves(c, max_error, rel_error)
        parts.append((p0, p1, r0, r1, np.full(len(p0), prim, np.int32), (strand + strand0).astype(np.int32), bound))
        strand0 += len(c.vertex_counts)
    cols = [np.concatenate(x) if parts else np.zeros((0,)) for x in zip(*parts)]
    return Segments(*cols)


# (lo, hi, device) -> RadixTree. ploc builds on the device; radix (the LBVH, kept for comparison)
# on the host.
TREE_BUILDERS = {"ploc": build_ploc_tree, "radix": lambda lo, hi, device=None: build_radix_tree(lo, hi)}


class CurveBVH:
    """Device-side fibre segments and their tree (warp_hair.ploc_bvh); `geometry` is what
    kernels take. `segments` are held in the tree's leaf order, which is how hits index them."""

    def __init__(self, seg: Segments, device=None, split_aspect: float | None = None, builder: str = "ploc"):
        if builder not in TREE_BUILDERS:
            raise ValueError(f"CurveBVH: builder {builder!r} is not one of {sorted(TREE_BUILDERS)}")
        if split_aspect is not None:
            seg = split_long_segments(seg, split_aspect)
        r = np.maximum(seg.r0, seg.r1)[:, None]
        self.device = wp.get_device(device)
        t0 = time.perf_counter()
        tree = TREE_BUILDERS[builder](np.minimum(seg.p0, seg.p1) - r, np.maximum(seg.p0, seg.p1) + r, device=self.device)
        self.build_seconds = time.perf_counter() - t0
        self.depth = tree.depth
        seg = Segments(*(np.ascontiguousarray(getattr(seg, f.name)[tree.order]) for f in fields(Segments)))
        self.segments = seg
        self.root = tree.root
        arr = lambda x, dt: wp.array(np.ascontiguousarray(x), dtype=dt, device=self.device)  # noqa: E731
        pad = lambda x: x if len(x) else np.zeros((1,) + x.shape[1:], x.dtype)  # noqa: E731  (no empty arrays)
        self.nodes = wp.empty(max(len(tree.child), 1), dtype=CurveNode, device=self.device)
        wp.launch(pack_nodes, len(tree.child), [arr(pad(tree.child), wp.vec2i), arr(pad(tree.lo), wp.vec3),
                                                arr(pad(tree.hi), wp.vec3), self.nodes], device=self.device)
        self.a = arr(pad(np.concatenate([seg.p0, seg.r0[:, None]], 1).astype(np.float32)), wp.vec4)
        self.b = arr(pad(np.concatenate([seg.p1, seg.r1[:, None]], 1).astype(np.float32)), wp.vec4)
        self.prim, self.strand = arr(pad(seg.prim), int), arr(pad(seg.strand), int)

    @classmethod
    def from_curves(cls, curves_list, device=None, max_error=None, split_aspect=None):
        return cls(curves_to_segments(curves_list, max_error), device, split_aspect)

    @property
    def geometry(self) -> CurveGeometry:
        g = CurveGeometry()
        g.root, g.nodes, g.a, g.b, g.prim, g.strand = self.root, self.nodes, self.a, self.b, self.prim, self.strand
        return g

    def intersect(self, origins, dirs):
        """Closest hits of unit-direction rays: (N, 4) [t, h, seg, strand] (seg -1: miss), (N, 3) tangents."""
        from .curve_traversal import closest_hit_kernel  # it imports this module
        o = wp.array(np.asarray(origins, np.float32), dtype=wp.vec3, device=self.device)
        d = wp.array(np.asarray(dirs, np.float32), dtype=wp.vec3, device=self.device)
        out = wp.empty(len(o), dtype=wp.vec4, device=self.device)
        tan = wp.empty(len(o), dtype=wp.vec3, device=self.device)
        wp.launch(closest_hit_kernel, len(o), [self.geometry, o, d, out, tan], device=self.device)
        return out.numpy(), tan.numpy()
