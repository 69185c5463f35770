"""Rays through the fibres' tree (warp_hair.curves.CurveGeometry): a closest-hit ray and an
any-hit ray traversed together (`curves_pair_hit`), and each alone.

Exit rays (after a BSDF sample or for shadows) start on the axis, at `hit.axis`, and pass
`start_seg = hit.seg`, `ignore_t = 2 * hit.radius`: the far-field BSDF already covers the fibre
itself, so hits on the same strand closer than its diameter are its own surface.

The pair: at a hair vertex the path tracer knows both the vertex's shadow ray and its next ray
before tracing either, and both start at the same point, so most nodes near the root and near
the start serve both. One traversal visits a node when either ray meets its box, in the
closest-hit ray's order (nearer child first), each stacked node carrying which rays still want
it; so a warp runs one traversal loop for the two rays, about as long as the longer of them,
where two loops in turn take the sum. The closest-hit ray sees exactly the nodes, in the order,
that it would alone, so its hit, ties included, is the same.

Leaves: a lane that meets a leaf does not test it at once but keeps descending (its next node
popped against its best hit so far) until every lane of the warp has a leaf waiting, or has met
a second one or run out of nodes; then the warp tests its leaves together (Aila and Laine 2009,
"speculative traversal"). The capsule test and a node visit cost about the same, so a warp that
mixes them in one step pays for both. Hits are exact either way: the waiting only makes the
culling interval shrink later. On the CPU, one lane a warp, each leaf is tested when met.

Nodes and segments are read element by element, as Warp reads struct and vector elements: one
16-byte load per node box through `__ldg` (a float4 layout) made the H100 megakernel 1.14x
slower, although the traversal kernels alone gained 3-6 % (RESULTS.md). All rays start at the
root: a climb from the ray's own leaf made CPU frames 1.3x faster but CUDA ones slower
(RESULTS.md), and cannot serve two rays at once.
"""

import os

import warp as wp

from .curves import CurveGeometry, CurveHit, ray_segment
from .radix_bvh import EMPTY, EntryStack, NodeStack, ray_box_entry, safe_inverse

# Leaves tested by the whole warp at once (module doc); WARP_PBR_SPECULATIVE_LEAVES=0 at import
# tests each leaf as it is met on CUDA too, for benchmarks to compare.
SPECULATIVE_LEAVES = os.environ.get("WARP_PBR_SPECULATIVE_LEAVES", "1") == "1"


@wp.func_native(f"""
#if defined(__CUDA_ARCH__) && {int(SPECULATIVE_LEAVES)}
return __all_sync(__activemask(), x) != 0;
#else
return x;
#endif
""")
def lanes_all(x: bool) -> bool:
    """x in every lane of the warp that runs this call with this one (one lane a warp on the CPU)."""
    ...


@wp.struct
class FibreRay:
    """A ray o + t d (unit d) over [0, t_max); seg: the segment it leaves (-1, with ignore_t 0,
    for rays that leave no fibre), whose strand's hits closer than ignore_t are skipped. on = 0: no ray."""
    o: wp.vec3
    d: wp.vec3
    t_max: float
    seg: int
    ignore_t: float
    on: int


@wp.func
def fibre_ray(o: wp.vec3, d: wp.vec3, t_max: float, seg: int, ignore_t: float) -> FibreRay:
    r = FibreRay()
    r.o = o
    r.d = d
    r.t_max = t_max
    r.seg = seg
    r.ignore_t = ignore_t
    r.on = 1
    return r


@wp.func
def leaving_strand(g: CurveGeometry, ray: FibreRay) -> int:
    """The strand of the segment the ray leaves (-1: none)."""
    if ray.seg >= 0:
        return g.strand[ray.seg]
    return -1


@wp.func
def own_fibre(g: CurveGeometry, s: int, t: float, ray: FibreRay, strand: int) -> bool:
    """Whether a hit at t on segment s is the surface of the fibre the ray leaves."""
    return t < ray.ignore_t and g.strand[s] == strand


@wp.func
def curves_pair_hit(g: CurveGeometry, a: FibreRay, b: FibreRay):
    """(a's closest fibre hit, whether a fibre blocks b), in one traversal (module doc). A ray
    with on = 0 takes no part: its result is a miss / False."""
    hit = CurveHit()
    hit.seg = -1
    hit.t = a.t_max
    best = wp.vec4(0.0)
    blocked = bool(False)
    inv_a = safe_inverse(a.d)
    inv_b = safe_inverse(b.d)
    strand_a = leaving_strand(g, a)
    strand_b = leaving_strand(g, b)
    stack = NodeStack()  # node * 2 + (1 if b wants it)
    entry = EntryStack()  # where a enters the node's box; -1: a does not want it
    sp = int(0)
    want_a = a.on != 0  # the rays that want the current node
    want_b = b.on != 0
    node = wp.where(want_a or want_b, g.root, EMPTY)
    leaf = EMPTY
    leaf_a = bool(False)
    leaf_b = bool(False)
    while node != EMPTY:
        while node != EMPTY:  # descend; the first leaf met waits (module doc, "Leaves")
            if node < 0:
                if leaf != EMPTY:
                    break
                leaf = node
                leaf_a = want_a
                leaf_b = want_b
                node = EMPTY
            else:
                nd = g.nodes[node]
                c = nd.child
                al = ray_box_entry(nd.lo_l, nd.hi_l, a.o, inv_a, 0.0, hit.t)
                ar = ray_box_entry(nd.lo_r, nd.hi_r, a.o, inv_a, 0.0, hit.t)
                bl = ray_box_entry(nd.lo_l, nd.hi_l, b.o, inv_b, 0.0, b.t_max)
                br = ray_box_entry(nd.lo_r, nd.hi_r, b.o, inv_b, 0.0, b.t_max)
                wal = want_a and al < 3.0e38
                war = want_a and ar < 3.0e38
                wbl = want_b and not blocked and bl < 3.0e38
                wbr = want_b and not blocked and br < 3.0e38
                # a's nearer child first, else the child a wants; where a wants neither, b's
                left = (wal and war and al <= ar) or (wal and not war)
                if not (wal or war):
                    left = (wbl and wbr and bl <= br) or (wbl and not wbr) or not (wbl or wbr)
                fa = wp.where(left, wal, war)
                fb = wp.where(left, wbl, wbr)
                sa = wp.where(left, war, wal)
                sb = wp.where(left, wbr, wbl)
                node = EMPTY
                if fa or fb:
                    node = wp.where(left, c[0], c[1])
                    want_a = fa
                    want_b = fb
                    if sa or sb:
                        stack[sp] = wp.where(left, c[1], c[0]) * 2 + wp.where(sb, 1, 0)
                        entry[sp] = wp.where(sa, wp.where(left, ar, al), -1.0)
                        sp += 1
                elif sa or sb:
                    node = wp.where(left, c[1], c[0])
                    want_a = sa
                    want_b = sb
            if lanes_all(leaf != EMPTY):
                break
            while node == EMPTY and sp > 0:
                sp -= 1
                pa = entry[sp] >= 0.0 and entry[sp] < hit.t
                pb = (stack[sp] & 1) != 0 and not blocked
                if pa or pb:
                    node = stack[sp] >> 1
                    want_a = pa
                    want_b = pb
        if leaf != EMPTY:
            s = -leaf - 1
            p = g.a[s]
            q = g.b[s]
            p0 = wp.vec3(p[0], p[1], p[2])
            p1 = wp.vec3(q[0], q[1], q[2])
            if leaf_a:
                r = ray_segment(a.o, a.d, p0, p1, p[3], q[3])
                if r[0] >= 0.0 and r[0] < hit.t and not own_fibre(g, s, r[0], a, strand_a):
                    hit.t = r[0]
                    hit.seg = s
                    best = r
            if leaf_b and not blocked:
                r = ray_segment(b.o, b.d, p0, p1, p[3], q[3])
                blocked = r[0] >= 0.0 and r[0] < b.t_max and not own_fibre(g, s, r[0], b, strand_b)
            leaf = EMPTY
        if blocked and a.on == 0:
            node = EMPTY
            sp = 0
        while node == EMPTY and sp > 0:
            sp -= 1
            pa = entry[sp] >= 0.0 and entry[sp] < hit.t
            pb = (stack[sp] & 1) != 0 and not blocked
            if pa or pb:
                node = stack[sp] >> 1
                want_a = pa
                want_b = pb
    if hit.seg < 0:
        hit.t = a.t_max
    else:
        e0 = g.a[hit.seg]
        e1 = g.b[hit.seg]
        p0 = wp.vec3(e0[0], e0[1], e0[2])
        ax = wp.vec3(e1[0], e1[1], e1[2]) - p0
        hit.h = best[1]
        hit.radius = best[3]
        hit.tangent = wp.normalize(ax)
        hit.axis = p0 + best[2] * ax
        hit.prim = g.prim[hit.seg]
        hit.strand = g.strand[hit.seg]
    return hit, blocked


@wp.func
def curves_closest_hit(g: CurveGeometry, o: wp.vec3, d: wp.vec3, t_max: float, start_seg: int,
                       ignore_t: float) -> CurveHit:
    """Closest fibre hit with t in [0, t_max) along the unit direction d (seg = -1: none);
    start_seg and ignore_t as in FibreRay."""
    hit, blocked = curves_pair_hit(g, fibre_ray(o, d, t_max, start_seg, ignore_t), FibreRay())
    return hit


@wp.func
def curves_any_hit(g: CurveGeometry, o: wp.vec3, d: wp.vec3, t_max: float, start_seg: int, ignore_t: float) -> bool:
    """Whether any fibre blocks [0, t_max) (shadow rays); same arguments as curves_closest_hit."""
    hit, blocked = curves_pair_hit(g, FibreRay(), fibre_ray(o, d, t_max, start_seg, ignore_t))
    return blocked


@wp.kernel
def closest_hit_kernel(g: CurveGeometry, origins: wp.array[wp.vec3], dirs: wp.array[wp.vec3],
                       out: wp.array[wp.vec4], tangents: wp.array[wp.vec3]):
    i = wp.tid()
    hit = curves_closest_hit(g, origins[i], dirs[i], 1.0e30, -1, 0.0)
    out[i] = wp.vec4(hit.t, hit.h, float(hit.seg), float(hit.strand))
    tangents[i] = hit.tangent
