"""USD BasisCurves -> linear segments -> our BVH (radix_bvh's layout, built by ploc_bvh, with
oriented child boxes from obb_build, packed on the device as one CurveNode per internal node and
two vec4 per segment), and ray-fibre hits that return h.

Each segment is a capsule: a cylinder around p0-p1 whose radius is r0..r1 interpolated at the
ray's closest approach, closed by spheres of radius r0 and r1 at the ends. A hit
returns t (where the ray enters), the unit tangent (p0 -> p1, root to tip) and h, the signed
offset across the fibre in [-1, 1] in the convention of warp_hair.bsdf: h = dot(e, y) / r with
e the ray's closest-approach offset from the axis and y = normalize(tangent x d).

Exit rays (after a BSDF sample or for shadows) start on the axis, at `hit.axis`, and pass
`start_seg = hit.seg`, `ignore_t = 2 * hit.radius`: the far-field BSDF already covers the fibre
itself, so hits on the same strand closer than its diameter are its own surface. Such a ray is
traversed from its segment's leaf upwards (`climb`): each ancestor's other child is searched
once, nearest fibres first, so inside dense hair the best hit (closest hit) or a blocker (any
hit) is found before the far subtrees, which the shrunken interval then culls at their root.
A search from the root instead meets many boxes that all contain the origin (entry 0) and
cannot tell which holds the near fibre. `CurveGeometry.from_leaf = 0` turns this off (A/B runs).
The climb is compiled in on the CPU only (`from_leaf_compiled`): there it made frames 1.3x
faster, while on an H100 the megakernel was slower with it, even switched off (RESULTS.md), so
CUDA kernels always start at the root.

Child boxes are oriented (warp_hair.obb_build, after Woop et al. 2014): locally parallel fibres
fill a box aligned with them far better than an axis-aligned one, so rays inside the hair meet
fewer boxes, above all in the long tail that keeps a warp waiting. Each node holds one frame
for both children; a step turns the ray into it once and runs two slab tests (`child_entries`).
On an H100 the frame got 1.11x faster (1.16x with hair_pt's register cap at 72). A CPU pays for
the bigger test and gains nothing from a shorter warp tail: here the frame took 1.15x longer in
one comparison and the same within noise in another (RESULTS.md, session 26).

On CUDA a node is read in four 16-byte loads through the read-only cache (`fetch_node`; the
64-byte record, its frame an int16 quaternion, keeps every one aligned), and a segment in two:
Warp would read them as scalars, its vector types being 4-byte aligned. Slab tests take
o * inv_d once per node, so a plane costs one FMA (`ray_box_entry`). The loops carry only the
best t and segment and push the farther child with selects, not branches: under hair_pt's
register cap the branchy form spilled its node and stack index at every step (H200 frame 1.03x;
with the 64-byte nodes 1.08x, RESULTS.md session 27).
"""

import os
import time
from dataclasses import dataclass, fields

import numpy as np
import warp as wp

from .obb_build import CurveNode, frame_from_quat, oriented_nodes
from .ploc_bvh import build_ploc_tree
from .radix_bvh import EMPTY, EntryStack, NodeStack, build_radix_tree, ray_box_entry, safe_inverse
from .tessellate import tessellate_curves


@wp.struct
class CurveGeometry:
    root: int  # the tree (warp_hair.radix_bvh layout, packed as CurveNode) over the segments, in its leaf order
    nodes: wp.array[CurveNode]
    a: wp.array[wp.vec4]  # segment start (xyz) and its radius (w), in leaf order
    b: wp.array[wp.vec4]  # segment end and its radius
    prim: wp.array[int]  # index of the Curves prim (material lookup)
    strand: wp.array[int]  # global strand index
    parent: wp.array[int]  # parent of each internal node (EMPTY at the root) ...
    leaf_parent: wp.array[int]  # ... and of each segment's leaf
    from_leaf: int  # 1: rays leaving a segment climb from its leaf (CPU only, module doc)


@wp.func_native("""
#if defined(__CUDA_ARCH__)
const float4 v = __ldg(reinterpret_cast<const float4*>(wp::address(arr, i)) + q);
return wp::vec4(v.x, v.y, v.z, v.w);
#else
const float* f = reinterpret_cast<const float*>(wp::address(arr, i)) + 4 * q;
return wp::vec4(f[0], f[1], f[2], f[3]);
#endif
""")
def node_quad(arr: wp.array[CurveNode], i: int, q: int) -> wp.vec4:
    """Floats 4q..4q+3 (q < 4) of node record i."""
    ...


@wp.func_native("""
#if defined(__CUDA_ARCH__)
const int4 v = __ldg(reinterpret_cast<const int4*>(wp::address(arr, i)));
return wp::vec4i(v.x, v.y, v.z, v.w);
#else
const int* c = reinterpret_cast<const int*>(wp::address(arr, i));  // the CUDA load, so CPU tests check its layout
return wp::vec4i(c[0], c[1], c[2], c[3]);
#endif
""")
def node_head(arr: wp.array[CurveNode], i: int) -> wp.vec4i:
    """The packed frame and the children of node record i (bytes 0..15)."""
    ...


@wp.func_native("""
#if defined(__CUDA_ARCH__)
const float4 v = __ldg(reinterpret_cast<const float4*>(wp::address(arr, i)));
return wp::vec4(v.x, v.y, v.z, v.w);
#else
return *wp::address(arr, i);
#endif
""")
def load_vec4(arr: wp.array[wp.vec4], i: int) -> wp.vec4:
    """arr[i] in one 16-byte load on CUDA."""
    ...


@wp.func
def fetch_node(g: CurveGeometry, k: int) -> CurveNode:
    h = node_head(g.nodes, k)
    q1 = node_quad(g.nodes, k, 1)
    q2 = node_quad(g.nodes, k, 2)
    q3 = node_quad(g.nodes, k, 3)
    nd = CurveNode()
    nd.quat = wp.vec2i(h[0], h[1])
    nd.child = wp.vec2i(h[2], h[3])
    nd.lo_l = wp.vec3(q1[0], q1[1], q1[2])
    nd.hi_l = wp.vec3(q1[3], q2[0], q2[1])
    nd.lo_r = wp.vec3(q2[2], q2[3], q3[0])
    nd.hi_r = wp.vec3(q3[1], q3[2], q3[3])
    return nd


@wp.func
def frame_ray(nd: CurveNode, o: wp.vec3, d: wp.vec3):
    """(o * inv_d, inv_d) of the ray taken into the node's frame, for ray_box_entry on its child
    boxes. The frame is linear, so t is the ray's own."""
    f = frame_from_quat(nd.quat)
    inv = safe_inverse(f * d)
    return wp.cw_mul(f * o, inv), inv


@wp.func
def child_entries(nd: CurveNode, o: wp.vec3, d: wp.vec3, t0: float, t1: float) -> wp.vec2:
    """Entries of the ray into both child boxes (3.0e38: missed): one turn of the ray, then two
    slab tests."""
    oid, inv = frame_ray(nd, o, d)
    return wp.vec2(ray_box_entry(nd.lo_l, nd.hi_l, oid, inv, t0, t1), ray_box_entry(nd.lo_r, nd.hi_r, oid, inv, t0, t1))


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
    a = load_vec4(g.a, s)
    b = load_vec4(g.b, s)
    return ray_segment(o, d, wp.vec3(a[0], a[1], a[2]), wp.vec3(b[0], b[1], b[2]), a[3], b[3])


@wp.func
def leaving_strand(g: CurveGeometry, start_seg: int) -> int:
    """The strand of the segment a ray leaves (-1: none), whose near hits the traversals skip."""
    if start_seg >= 0:
        return g.strand[start_seg]
    return -1


# 1 where the leaf-upwards climb is compiled in (the CPU), 0 on CUDA (module doc). A compile-time
# constant, not a runtime flag: with the climb compiled in and switched off (from_leaf = 0) the
# H100 megakernel stayed about 1.09x slower than without it (estimated across two calls).
# WARP_PBR_CUDA_LEAF_CLIMB=1 at import compiles it in on CUDA too, for benchmarks to compare.
CUDA_LEAF_CLIMB = os.environ.get("WARP_PBR_CUDA_LEAF_CLIMB", "0") == "1"


@wp.func_native(f"""
#if defined(__CUDA_ARCH__)
return {int(CUDA_LEAF_CLIMB)};
#else
return 1;
#endif
""")
def from_leaf_compiled() -> int:
    ...


@wp.func
def traversal_start(g: CurveGeometry, start_seg: int) -> wp.vec3i:
    """(first node, the node climbed from, its parent) for a ray leaving start_seg (-1: none)."""
    if start_seg >= 0 and g.from_leaf != 0 and from_leaf_compiled() != 0:
        return wp.vec3i(-start_seg - 1, -start_seg - 1, g.leaf_parent[start_seg])
    return wp.vec3i(g.root, EMPTY, EMPTY)


@wp.func
def climb(g: CurveGeometry, at: wp.vec3i, o: wp.vec3, d: wp.vec3, t0: float, t1: float) -> wp.vec3i:
    """One step up from at = (_, node climbed from, its parent): the parent's other child if the
    ray meets its box within [t0, t1] (else EMPTY), the parent, and the parent's parent."""
    nd = fetch_node(g, at[2])
    c = nd.child
    lo = nd.lo_l
    hi = nd.hi_l
    sib = c[0]
    if c[0] == at[1]:
        lo = nd.lo_r
        hi = nd.hi_r
        sib = c[1]
    oid, inv = frame_ray(nd, o, d)
    node = wp.where(ray_box_entry(lo, hi, oid, inv, t0, t1) < 3.0e38, sib, EMPTY)
    return wp.vec3i(node, at[2], g.parent[at[2]])


@wp.func
def hit_record(g: CurveGeometry, s: int, t: float, o: wp.vec3, d: wp.vec3) -> CurveHit:
    """The CurveHit of segment s entered at t (s = -1: none, t the interval's end). h, the
    radius and the axis point come from the segment's test run again: the traversal keeps only
    t and s, so that fewer of its values are live per node."""
    hit = CurveHit()
    hit.seg = s
    hit.t = t
    if s >= 0:
        r = segment_entry(g, s, o, d)
        sa = g.a[s]
        sb = g.b[s]
        p0 = wp.vec3(sa[0], sa[1], sa[2])
        a = wp.vec3(sb[0], sb[1], sb[2]) - p0
        hit.h = r[1]
        hit.radius = r[3]
        hit.tangent = wp.normalize(a)
        hit.axis = p0 + r[2] * a
        hit.prim = g.prim[s]
        hit.strand = g.strand[s]
    return hit


@wp.func
def curves_closest_hit(g: CurveGeometry, o: wp.vec3, d: wp.vec3, t_min: float, t_max: float,
                       start_seg: int, ignore_t: float) -> CurveHit:
    """Closest fibre hit with t in [t_min, t_max) along the unit direction d (seg = -1: none).

    start_seg: the segment the ray leaves (-1, with ignore_t 0, for camera rays); hits on its
    strand closer than `ignore_t` are skipped. Nearest child first, and a pushed child whose
    box starts beyond the best hit is dropped."""
    t_hit = t_max
    s_hit = int(-1)
    stack = NodeStack()
    entry = EntryStack()
    sp = int(0)
    ignore_strand = leaving_strand(g, start_seg)
    at = traversal_start(g, start_seg)
    node = at[0]
    while node != EMPTY:
        if node < 0:
            s = -node - 1
            t = segment_entry(g, s, o, d)[0]
            if t >= t_min and t < t_hit and (t >= ignore_t or g.strand[s] != ignore_strand):
                t_hit = t
                s_hit = s
            node = EMPTY
        else:
            nd = fetch_node(g, node)
            c = nd.child
            te = child_entries(nd, o, d, t_min, t_hit)
            # Branch-free push of the farther child (a miss enters at 3.0e38, so with one child
            # hit nothing is pushed): written as selects, the loop keeps node and sp in registers.
            left_first = te[0] <= te[1]
            stack[sp] = wp.where(left_first, c[1], c[0])
            entry[sp] = wp.max(te[0], te[1])
            sp += wp.where(wp.max(te[0], te[1]) < 3.0e38, 1, 0)
            node = wp.where(wp.min(te[0], te[1]) < 3.0e38, wp.where(left_first, c[0], c[1]), EMPTY)
        while node == EMPTY and sp > 0:
            sp -= 1
            if entry[sp] < t_hit:
                node = stack[sp]
        while node == EMPTY and at[2] != EMPTY:
            at = climb(g, at, o, d, t_min, t_hit)
            node = at[0]
    return hit_record(g, s_hit, t_hit, o, d)


@wp.func
def curves_any_hit(g: CurveGeometry, o: wp.vec3, d: wp.vec3, t_min: float, t_max: float,
                   start_seg: int, ignore_t: float) -> bool:
    """Whether any fibre blocks [t_min, t_max) (shadow rays); same arguments as closest_hit."""
    stack = NodeStack()
    sp = int(0)
    ignore_strand = leaving_strand(g, start_seg)
    at = traversal_start(g, start_seg)
    node = at[0]
    while node != EMPTY:
        if node < 0:
            s = -node - 1
            r = segment_entry(g, s, o, d)
            if r[0] >= t_min and r[0] < t_max and (r[0] >= ignore_t or g.strand[s] != ignore_strand):
                return True
            node = EMPTY
        else:
            nd = fetch_node(g, node)
            c = nd.child
            te = child_entries(nd, o, d, t_min, t_max)
            tl = te[0]
            tr = te[1]
            # Nearer child first: in dense hair a shadow ray is most often blocked close to
            # where it starts, so this tends to end the traversal sooner (push as in closest hit).
            left_first = tl <= tr
            stack[sp] = wp.where(left_first, c[1], c[0])
            sp += wp.where(wp.max(tl, tr) < 3.0e38, 1, 0)
            node = wp.where(wp.min(tl, tr) < 3.0e38, wp.where(left_first, c[0], c[1]), EMPTY)
        if node == EMPTY and sp > 0:
            sp -= 1
            node = stack[sp]
        while node == EMPTY and at[2] != EMPTY:
            at = climb(g, at, o, d, t_min, t_max)
            node = at[0]
    return False


@wp.kernel
def closest_hit_kernel(g: CurveGeometry, origins: wp.array[wp.vec3], dirs: wp.array[wp.vec3],
                       out: wp.array[wp.vec4], tangents: wp.array[wp.vec3]):
    i = wp.tid()
    hit = curves_closest_hit(g, origins[i], dirs[i], 0.0, 1.0e30, -1, 0.0)
    out[i] = wp.vec4(hit.t, hit.h, float(hit.seg), float(hit.strand))
    tangents[i] = hit.tangent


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


def require_16_byte_aligned(name: str, arr: wp.array) -> None:
    """Raise if arr's data does not start on a 16-byte boundary (Warp's own allocations do), or
    its stride breaks it."""
    if arr.ptr % 16 or any(st % 16 for st in arr.strides):
        raise RuntimeError(f"{name}: the array at {arr.ptr:#x} is not 16-byte aligned")


def tree_parents(child: np.ndarray, n_items: int) -> tuple[np.ndarray, np.ndarray]:
    """(parent of each internal node, parent of each leaf), EMPTY where there is none."""
    parent = np.full(len(child), int(EMPTY), np.int32)
    leaf_parent = np.full(n_items, int(EMPTY), np.int32)
    k = np.repeat(np.arange(len(child), dtype=np.int32), 2)
    c = np.asarray(child, np.int64).reshape(-1)
    parent[c[c >= 0]] = k[c >= 0]
    leaf_parent[-c[c < 0] - 1] = k[c < 0]
    return parent, leaf_parent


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
        a = pad(np.concatenate([seg.p0, seg.r0[:, None]], 1).astype(np.float32))
        b = pad(np.concatenate([seg.p1, seg.r1[:, None]], 1).astype(np.float32))
        # One 32-byte record per segment, a and b side by side, read through strided views: a
        # leaf test touches one sector, not two (H100 frame 2.74 against 2.79 s, RESULTS.md s28).
        self._ab = arr(np.stack([a, b], 1), wp.vec4)
        self.a, self.b = self._ab[:, 0], self._ab[:, 1]
        self.prim, self.strand = arr(pad(seg.prim), int), arr(pad(seg.strand), int)
        parent, leaf_parent = tree_parents(tree.child, len(tree.order))
        self.parent, self.leaf_parent = arr(pad(parent), int), arr(pad(leaf_parent), int)
        self.nodes = wp.zeros(max(len(tree.child), 1), dtype=CurveNode, device=self.device)
        self.oriented_share = 0.0  # child boxes kept oriented (the rest are axis-aligned)
        if len(tree.child):
            t1 = time.perf_counter()
            self.oriented_share = oriented_nodes(tree.child, tree.lo, tree.hi, self.a, self.b, self.parent,
                                                 self.leaf_parent, self.nodes)
            self.build_seconds += time.perf_counter() - t1
        self.from_leaf = 1
        for name in ("nodes", "a", "b"):  # fetch_node and load_vec4 read 16-byte words on CUDA
            require_16_byte_aligned(f"CurveBVH.{name}", getattr(self, name))

    @classmethod
    def from_curves(cls, curves_list, device=None, max_error=None, split_aspect=None):
        return cls(curves_to_segments(curves_list, max_error), device, split_aspect)

    @property
    def geometry(self) -> CurveGeometry:
        g = CurveGeometry()
        g.root, g.nodes, g.a, g.b, g.prim, g.strand = self.root, self.nodes, self.a, self.b, self.prim, self.strand
        g.parent, g.leaf_parent, g.from_leaf = self.parent, self.leaf_parent, self.from_leaf
        return g

    def intersect(self, origins, dirs):
        """Closest hits of unit-direction rays: (N, 4) [t, h, seg, strand] (seg -1: miss), (N, 3) tangents."""
        o = wp.array(np.asarray(origins, np.float32), dtype=wp.vec3, device=self.device)
        d = wp.array(np.asarray(dirs, np.float32), dtype=wp.vec3, device=self.device)
        out = wp.empty(len(o), dtype=wp.vec4, device=self.device)
        tan = wp.empty(len(o), dtype=wp.vec3, device=self.device)
        wp.launch(closest_hit_kernel, len(o), [self.geometry, o, d, out, tan], device=self.device)
        return out.numpy(), tan.numpy()
