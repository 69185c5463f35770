"""Rays through the fibres' tree (warp_hair.curves.CurveGeometry): closest hit, any hit, and the
same traversal as a state that a kernel can pause and resume (`CurveRay`).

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

Nodes and segments are read element by element, as Warp reads struct and vector elements: one
16-byte load per node box through `__ldg` (a float4 layout) made the H100 megakernel 1.14x
slower, although the traversal kernels alone gained 3-6 % (RESULTS.md).

A traversal's whole state but its stack is a `CurveRay`: `curve_ray_begin` starts one,
`curve_ray_visit` visits its next node, and the caller pushes, pops and climbs
(`curves_trace` is that loop). The stack stays with the caller because Warp passes vectors by
value, so a function cannot keep one between calls. Closest-hit and any-hit rays take the same
steps; an any-hit ray ends at its first blocker. The hair path tracer's megakernel
(warp_hair.pathtrace) runs each lane's rays, path and shadow rays alike, through one such loop,
and leaves it when few lanes of the warp still traverse (`lanes_active`).
"""

import os

import warp as wp

from .curves import CurveGeometry, CurveHit, segment_entry
from .radix_bvh import EMPTY, EntryStack, NodeStack, ray_box_entry, safe_inverse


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
def climb(g: CurveGeometry, at: wp.vec3i, o: wp.vec3, inv_d: wp.vec3, t0: float, t1: float) -> wp.vec3i:
    """One step up from at = (_, node climbed from, its parent): the parent's other child if the
    ray meets its box within [t0, t1] (else EMPTY), the parent, and the parent's parent."""
    nd = g.nodes[at[2]]
    c = nd.child
    lo = nd.lo_l
    hi = nd.hi_l
    sib = c[0]
    if c[0] == at[1]:
        lo = nd.lo_r
        hi = nd.hi_r
        sib = c[1]
    node = wp.where(ray_box_entry(lo, hi, o, inv_d, t0, t1) < 3.0e38, sib, EMPTY)
    return wp.vec3i(node, at[2], g.parent[at[2]])


@wp.func_native("""
#if defined(__CUDA_ARCH__)
return __popc(__activemask());
#else
return 1;
#endif
""")
def lanes_active() -> int:
    """Lanes of the calling warp that run this call together (1 on the CPU: one lane a warp)."""
    ...


@wp.struct
class CurveRay:
    """A fibre traversal between two steps, its stack aside (module doc)."""
    o: wp.vec3
    d: wp.vec3
    inv_d: wp.vec3
    t_min: float
    t: float  # the best hit's t, or the ray's end while there is none
    any_hit: int  # 1: the first blocker ends the traversal
    ignore_strand: int  # hits on this strand closer than ignore_t are the ray's own fibre
    ignore_t: float
    node: int  # the next node to visit (EMPTY: pop, climb, or the traversal is over)
    at: wp.vec3i  # the leaf climb's place (traversal_start)
    seg: int  # the best hit's segment (-1: none)
    hit: wp.vec3  # its (h, u, r) from ray_segment


@wp.func
def curve_ray_begin(g: CurveGeometry, o: wp.vec3, d: wp.vec3, t_min: float, t_max: float, start_seg: int,
                    ignore_t: float, any_hit: int) -> CurveRay:
    """A ray along the unit direction d over [t_min, t_max); start_seg: the segment it leaves
    (-1, with ignore_t 0, for camera rays)."""
    ray = CurveRay()
    ray.o = o
    ray.d = d
    ray.inv_d = safe_inverse(d)
    ray.t_min = t_min
    ray.t = t_max
    ray.any_hit = any_hit
    ray.ignore_strand = leaving_strand(g, start_seg)
    ray.ignore_t = ignore_t
    ray.at = traversal_start(g, start_seg)
    ray.node = ray.at[0]
    ray.seg = -1
    return ray


@wp.func
def curve_ray_visit(g: CurveGeometry, ray: CurveRay):
    """Visit ray.node: its segment (a leaf) or its two child boxes, nearer child next. Returns
    (the ray, the child to push or EMPTY, that child's entry t)."""
    out = ray
    out.node = EMPTY
    push = EMPTY
    push_t = float(0.0)
    if ray.node < 0:
        s = -ray.node - 1
        r = segment_entry(g, s, ray.o, ray.d)
        if r[0] >= ray.t_min and r[0] < ray.t and (r[0] >= ray.ignore_t or g.strand[s] != ray.ignore_strand):
            out.t = r[0]
            out.seg = s
            out.hit = wp.vec3(r[1], r[2], r[3])
            if ray.any_hit != 0:
                out.at = wp.vec3i(EMPTY, EMPTY, EMPTY)  # nothing left to climb (the caller drops its stack)
    else:
        nd = g.nodes[ray.node]
        c = nd.child
        tl = ray_box_entry(nd.lo_l, nd.hi_l, ray.o, ray.inv_d, ray.t_min, ray.t)
        tr = ray_box_entry(nd.lo_r, nd.hi_r, ray.o, ray.inv_d, ray.t_min, ray.t)
        if tl < 3.0e38 and tr < 3.0e38:
            near_left = tl <= tr
            push = wp.where(near_left, c[1], c[0])
            push_t = wp.max(tl, tr)
            out.node = wp.where(near_left, c[0], c[1])
        elif tl < 3.0e38:
            out.node = c[0]
        elif tr < 3.0e38:
            out.node = c[1]
    return out, push, push_t


@wp.func
def curve_ray_ended(ray: CurveRay) -> bool:
    """An any-hit ray that found its blocker: the caller drops its stack."""
    return ray.any_hit != 0 and ray.seg >= 0


@wp.func
def curve_ray_climb(g: CurveGeometry, ray: CurveRay) -> CurveRay:
    """With the stack spent: climb towards the root to the next ancestor whose other child the
    ray meets before its best hit (a no-op where the climb is not compiled in)."""
    out = ray
    if from_leaf_compiled() != 0:
        while out.node == EMPTY and out.at[2] != EMPTY:
            out.at = climb(g, out.at, out.o, out.inv_d, out.t_min, out.t)
            out.node = out.at[0]
    return out


@wp.func
def curve_ray_hit(g: CurveGeometry, ray: CurveRay) -> CurveHit:
    """The finished ray's closest hit (seg = -1 and t = the ray's end on a miss)."""
    hit = CurveHit()
    hit.seg = ray.seg
    hit.t = ray.t
    if ray.seg >= 0:
        sa = g.a[ray.seg]
        sb = g.b[ray.seg]
        p0 = wp.vec3(sa[0], sa[1], sa[2])
        a = wp.vec3(sb[0], sb[1], sb[2]) - p0
        hit.h = ray.hit[0]
        hit.radius = ray.hit[2]
        hit.tangent = wp.normalize(a)
        hit.axis = p0 + ray.hit[1] * a
        hit.prim = g.prim[ray.seg]
        hit.strand = g.strand[ray.seg]
    return hit


@wp.func
def curves_trace(g: CurveGeometry, o: wp.vec3, d: wp.vec3, t_min: float, t_max: float, start_seg: int,
                 ignore_t: float, any_hit: int) -> CurveRay:
    """A whole traversal (curve_ray_begin's arguments). A pushed child whose box starts beyond
    the best hit is dropped when popped."""
    stack = NodeStack()
    entry = EntryStack()
    sp = int(0)
    ray = curve_ray_begin(g, o, d, t_min, t_max, start_seg, ignore_t, any_hit)
    while ray.node != EMPTY:
        ray, push, push_t = curve_ray_visit(g, ray)
        if push != EMPTY:
            stack[sp] = push
            entry[sp] = push_t
            sp += 1
        if curve_ray_ended(ray):
            sp = 0
        while ray.node == EMPTY and sp > 0:
            sp -= 1
            if entry[sp] < ray.t:
                ray.node = stack[sp]
        ray = curve_ray_climb(g, ray)
    return ray


@wp.func
def curves_closest_hit(g: CurveGeometry, o: wp.vec3, d: wp.vec3, t_min: float, t_max: float,
                       start_seg: int, ignore_t: float) -> CurveHit:
    """Closest fibre hit with t in [t_min, t_max) along the unit direction d (seg = -1: none).
    start_seg: the segment the ray leaves (-1, with ignore_t 0, for camera rays); hits on its
    strand closer than `ignore_t` are skipped."""
    return curve_ray_hit(g, curves_trace(g, o, d, t_min, t_max, start_seg, ignore_t, 0))


@wp.func
def curves_any_hit(g: CurveGeometry, o: wp.vec3, d: wp.vec3, t_min: float, t_max: float,
                   start_seg: int, ignore_t: float) -> bool:
    """Whether any fibre blocks [t_min, t_max) (shadow rays); same arguments as closest_hit.
    Nearer child first: in dense hair a shadow ray is most often blocked close to where it starts."""
    return curves_trace(g, o, d, t_min, t_max, start_seg, ignore_t, 1).seg >= 0


@wp.kernel
def closest_hit_kernel(g: CurveGeometry, origins: wp.array[wp.vec3], dirs: wp.array[wp.vec3],
                       out: wp.array[wp.vec4], tangents: wp.array[wp.vec3]):
    i = wp.tid()
    hit = curves_closest_hit(g, origins[i], dirs[i], 0.0, 1.0e30, -1, 0.0)
    out[i] = wp.vec4(hit.t, hit.h, float(hit.seg), float(hit.strand))
    tangents[i] = hit.tangent
