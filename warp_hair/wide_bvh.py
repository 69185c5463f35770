"""The fibres' binary tree (warp_hair.radix_bvh layout) collapsed into a 4-wide one.

Every internal node at even depth becomes a 4-wide node whose children are its grandchildren
(or a child itself, where that child is a leaf): half the levels, so a ray fetches about half
as many nodes, each holding the four boxes it tests in one step (Wald et al. 2008, "Getting
rid of packets"; on GPUs, Ylitie et al. 2017). A traversal tests the four boxes, takes the
nearest hit child and pushes the others farthest first (`nearest_first`).

Layout: node k holds `box_lo[i], box_hi[i]` and `child[i]` for slots i = 0..3; a child c >= 0
is a 4-wide node, c < 0 the leaf of segment -c - 1 (as in radix_bvh), EMPTY an unused slot,
whose box must not be tested (an inverted box is not empty to a min/max slab test). The root
is node 0, or a leaf, or EMPTY, as in the binary tree. The 4-wide tree is at most
ceil(depth / 2) levels deep, so a stack of WIDE_STACK entries (3 pushes per level) suffices.
"""

import numpy as np
import warp as wp

from .radix_bvh import EMPTY, MAX_DEPTH, RadixTree, ray_box_entry

WIDTH = 4
WIDE_STACK = 3 * (MAX_DEPTH // 2)
WideNodeStack = wp.types.vector(length=WIDE_STACK, dtype=wp.int32)
WideEntryStack = wp.types.vector(length=WIDE_STACK, dtype=wp.float32)


@wp.struct
class CurveNode:
    """A 4-wide internal node, packed: its children's boxes and ids in one 112-byte record."""
    lo0: wp.vec3
    hi0: wp.vec3
    lo1: wp.vec3
    hi1: wp.vec3
    lo2: wp.vec3
    hi2: wp.vec3
    lo3: wp.vec3
    hi3: wp.vec3
    child: wp.vec4i


def collapse_to_wide(tree: RadixTree) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """(child (M, 4) int32, lo (M, 4, 3), hi (M, 4, 3) float32, root) of the 4-wide tree."""
    m = len(tree.child)
    if m == 0 or tree.root < 0 or tree.root == int(EMPTY):
        return (np.full((1, WIDTH), int(EMPTY), np.int32), np.zeros((1, WIDTH, 3), np.float32),
                np.zeros((1, WIDTH, 3), np.float32), int(tree.root))
    depth = np.zeros(m, np.int64)
    front, level = np.array([tree.root]), 0
    while len(front):
        depth[front] = level
        c = tree.child[front].reshape(-1)
        front, level = c[c >= 0], level + 1
    even = np.flatnonzero(depth % 2 == 0)
    new_id = np.full(m, -1, np.int64)
    new_id[even] = np.arange(len(even))
    child = np.full((len(even), WIDTH), int(EMPTY), np.int64)
    lo, hi = np.zeros((len(even), WIDTH, 3), np.float32), np.zeros((len(even), WIDTH, 3), np.float32)
    for side in (0, 1):
        c = tree.child[even, side].astype(np.int64)
        inner = c >= 0
        leaf = ~inner
        # A leaf child keeps its own slot and box; slot 2 side + 1 stays EMPTY.
        child[leaf, 2 * side] = c[leaf]
        lo[leaf, 2 * side], hi[leaf, 2 * side] = tree.lo[2 * even[leaf] + side], tree.hi[2 * even[leaf] + side]
        g = c[inner]
        for j in (0, 1):
            gc = tree.child[g, j].astype(np.int64)
            child[inner, 2 * side + j] = np.where(gc >= 0, new_id[np.maximum(gc, 0)], gc)
            lo[inner, 2 * side + j], hi[inner, 2 * side + j] = tree.lo[2 * g + j], tree.hi[2 * g + j]
    return child.astype(np.int32), lo, hi, int(new_id[tree.root])


@wp.kernel
def pack_wide_nodes(child: wp.array[wp.vec4i], lo: wp.array2d[wp.vec3], hi: wp.array2d[wp.vec3],
                    nodes: wp.array[CurveNode]):
    k = wp.tid()
    nd = CurveNode()
    nd.lo0 = lo[k, 0]
    nd.hi0 = hi[k, 0]
    nd.lo1 = lo[k, 1]
    nd.hi1 = hi[k, 1]
    nd.lo2 = lo[k, 2]
    nd.hi2 = hi[k, 2]
    nd.lo3 = lo[k, 3]
    nd.hi3 = hi[k, 3]
    nd.child = child[k]
    nodes[k] = nd


@wp.func
def _swap_if_farther(t: wp.vec4, c: wp.vec4i, i: int, j: int):
    if t[j] < t[i]:
        ti = t[i]
        t[i] = t[j]
        t[j] = ti
        ci = c[i]
        c[i] = c[j]
        c[j] = ci
    return t, c


@wp.func
def child_entries(nd: CurveNode, o: wp.vec3, inv_d: wp.vec3, t0: float, t1: float) -> wp.vec4:
    """Entry t of the ray into each child box within [t0, t1], 3e38 for a miss or an EMPTY slot."""
    c = nd.child
    return wp.vec4(wp.where(c[0] != EMPTY, ray_box_entry(nd.lo0, nd.hi0, o, inv_d, t0, t1), 3.0e38),
                   wp.where(c[1] != EMPTY, ray_box_entry(nd.lo1, nd.hi1, o, inv_d, t0, t1), 3.0e38),
                   wp.where(c[2] != EMPTY, ray_box_entry(nd.lo2, nd.hi2, o, inv_d, t0, t1), 3.0e38),
                   wp.where(c[3] != EMPTY, ray_box_entry(nd.lo3, nd.hi3, o, inv_d, t0, t1), 3.0e38))


@wp.func
def nearest_first(t: wp.vec4, c: wp.vec4i):
    """The four (entry, child) pairs sorted by entry (a 5-comparator network); misses carry
    entry 3e38 and so come last."""
    t, c = _swap_if_farther(t, c, 0, 1)
    t, c = _swap_if_farther(t, c, 2, 3)
    t, c = _swap_if_farther(t, c, 0, 2)
    t, c = _swap_if_farther(t, c, 1, 3)
    t, c = _swap_if_farther(t, c, 1, 2)
    return t, c
