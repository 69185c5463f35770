"""A binary BVH over boxes that kernels traverse nearest child first (the fibres' BVH): its
layout, its traversal helpers, and the LBVH build (warp_hair.ploc_bvh builds the fibres' tree in
this layout since commit fff5e62, and falls back to this build).

wp.Bvh keeps its nodes private and visits children in a fixed order, so a closest-hit ray that
starts inside dense hair tests far fibres before its near one. This tree is ours: a binary
radix tree over 63-bit Morton codes of the box centres (LBVH, Lauterbach et al. 2009), built on
the host with numpy one level at a time (each range splits where its codes' highest differing
bit flips). Each internal node stores both children's boxes, so a traversal step reads one
node, tests both children and descends into the nearer (Aila & Laine 2009).

Layout (`RadixTree`): internal node k has children `child[k] = (l, r)` and boxes
`lo[2k], hi[2k]` (left) and `lo[2k + 1], hi[2k + 1]` (right). A child c >= 0 is an internal
node; c < 0 is the leaf holding item `order[-c - 1]`, so items are addressed in tree order
(callers reorder their arrays by `order`, which also makes neighbouring leaves neighbours in
memory). The root is node 0, or leaf -1 for one item, or EMPTY for none. No path is deeper
than MAX_DEPTH (ranges that would go deeper split at their median), so a traversal stack of
MAX_DEPTH entries cannot overflow.
"""

from dataclasses import dataclass

import numpy as np
import warp as wp

MAX_DEPTH = 64
EMPTY = wp.constant(2147483647)  # "no node": the root of an empty tree, or nothing left to visit
BOX_PAD = 1.0e-6  # relative padding: float32 slab tests must not miss a box a fibre touches

NodeStack = wp.types.vector(length=MAX_DEPTH, dtype=wp.int32)
EntryStack = wp.types.vector(length=MAX_DEPTH, dtype=wp.float32)


@dataclass
class RadixTree:
    """Host-side tree (numpy); see the module docstring for the layout."""
    child: np.ndarray  # (n - 1, 2) int32
    lo: np.ndarray  # (2 (n - 1), 3) float32 child boxes
    hi: np.ndarray
    order: np.ndarray  # (n,) item index of each leaf
    root: int
    depth: int  # levels of internal nodes on the longest root-to-leaf path


def _spread_bits(v: np.ndarray) -> np.ndarray:
    """21-bit integers -> every third bit of a uint64 (Morton interleaving)."""
    v = v.astype(np.uint64) & np.uint64(0x1FFFFF)
    for shift, mask in ((32, 0x1F00000000FFFF), (16, 0x1F0000FF0000FF), (8, 0x100F00F00F00F00F),
                        (4, 0x10C30C30C30C30C3), (2, 0x1249249249249249)):
        v = (v | (v << np.uint64(shift))) & np.uint64(mask)
    return v


def morton_codes(centres: np.ndarray) -> np.ndarray:
    c = np.asarray(centres, np.float64)
    lo, ext = c.min(0), np.ptp(c, axis=0)
    q = np.floor((c - lo) / np.maximum(ext, 1e-30) * (2**21 - 1)).astype(np.int64)
    return (_spread_bits(q[:, 0]) << np.uint64(2)) | (_spread_bits(q[:, 1]) << np.uint64(1)) | _spread_bits(q[:, 2])


def _highest_bit(x: np.ndarray) -> np.ndarray:
    """Index of the highest set bit of nonzero uint64s (exact, unlike log2 in float64)."""
    hb = np.zeros(len(x), np.int64)
    for sh in (32, 16, 8, 4, 2, 1):
        up = (x >> (hb + sh).astype(np.uint64)) != 0
        hb += sh * up
    return hb


def _splits(code: np.ndarray, s: np.ndarray, e: np.ndarray, depth: int) -> np.ndarray:
    """Split position of each leaf range [s, e) (sizes >= 2)."""
    x = code[s] ^ code[e - 1]
    split = (s + e) // 2
    # Ranges that might pass MAX_DEPTH, and runs of equal codes, split at their median.
    ok = (x != 0) & (depth + np.ceil(np.log2(e - s)) < MAX_DEPTH - 1)
    if ok.any():
        b = _highest_bit(x[ok]).astype(np.uint64)
        first_set = ((code[s[ok]] >> b) | np.uint64(1)) << b
        split[ok] = np.searchsorted(code, first_set, side="left")
    return split


def build_radix_tree(lo: np.ndarray, hi: np.ndarray) -> RadixTree:
    """Tree over the boxes [lo, hi] (n, 3)."""
    n = len(lo)
    lo, hi = np.asarray(lo, np.float64), np.asarray(hi, np.float64)
    if n == 0:
        return RadixTree(np.zeros((0, 2), np.int32), np.zeros((0, 3), np.float32), np.zeros((0, 3), np.float32),
                         np.zeros(0, np.int64), int(EMPTY), 0)
    code = morton_codes(0.5 * (lo + hi))
    order = np.argsort(code, kind="stable")
    code = code[order]
    pad = BOX_PAD * (hi - lo + np.abs(lo) + np.abs(hi)).max(1, keepdims=True)
    leaf_lo, leaf_hi = (lo - pad)[order], (hi + pad)[order]
    child = np.zeros((max(n - 1, 0), 2), np.int64)
    levels = []  # per level: node ids
    s, e, ids = np.array([0]), np.array([n]), np.array([0])
    next_id, depth = 1, 0
    while len(ids) and n > 1:
        levels.append(ids)
        split = _splits(code, s, e, depth)
        sides = []
        for a, b in ((s, split), (split, e)):
            inner = b - a > 1
            c = -(a + 1)  # leaf of item a (tree order)
            c[inner] = next_id + np.arange(inner.sum())
            next_id += int(inner.sum())
            sides.append((c, a[inner], b[inner], c[inner]))
        child[ids, 0], child[ids, 1] = sides[0][0], sides[1][0]
        s = np.concatenate([sides[0][1], sides[1][1]])
        e = np.concatenate([sides[0][2], sides[1][2]])
        ids = np.concatenate([sides[0][3], sides[1][3]])
        depth += 1
    clo, chi = child_boxes(child, levels, leaf_lo, leaf_hi)
    return RadixTree(child.astype(np.int32), clo, chi, order, 0 if n > 1 else -1, depth)


def child_boxes(child: np.ndarray, levels: list, leaf_lo: np.ndarray, leaf_hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The layout's (lo, hi) child boxes (float32) of the tree `child` (node ids as stored),
    whose internal nodes `levels` lists by depth; leaf boxes are in tree order."""
    m = len(child)
    node_lo, node_hi = np.zeros((m, 3)), np.zeros((m, 3))
    box = lambda c, nb, lb: np.where((c < 0)[:, None], lb[np.maximum(-c - 1, 0)], nb[np.maximum(c, 0)])  # noqa: E731
    for ids in reversed(levels):  # children before parents
        l, r = child[ids, 0], child[ids, 1]
        node_lo[ids] = np.minimum(box(l, node_lo, leaf_lo), box(r, node_lo, leaf_lo))
        node_hi[ids] = np.maximum(box(l, node_hi, leaf_hi), box(r, node_hi, leaf_hi))
    flat = child.reshape(-1)
    return box(flat, node_lo, leaf_lo).astype(np.float32), box(flat, node_hi, leaf_hi).astype(np.float32)


@wp.func
def safe_inverse(d: wp.vec3) -> wp.vec3:
    """1 / d with zero components replaced by huge finite ones (no 0 * inf in slab tests)."""
    tiny = 1.0e-20
    return wp.vec3(1.0 / wp.where(wp.abs(d[0]) < tiny, wp.where(d[0] < 0.0, -tiny, tiny), d[0]),
                   1.0 / wp.where(wp.abs(d[1]) < tiny, wp.where(d[1] < 0.0, -tiny, tiny), d[1]),
                   1.0 / wp.where(wp.abs(d[2]) < tiny, wp.where(d[2] < 0.0, -tiny, tiny), d[2]))


@wp.func
def ray_box_entry(lo: wp.vec3, hi: wp.vec3, oid: wp.vec3, inv_d: wp.vec3, t0: float, t1: float) -> float:
    """Where the ray o + t d enters the box within [t0, t1] (slab test), or EMPTY's float (a miss).
    oid = o * inv_d, taken once per ray, so that each plane costs one FMA; its rounding, like
    that of lo - o, is of the order of float epsilon times |o|, which BOX_PAD absorbs."""
    a = wp.cw_mul(lo, inv_d) - oid
    b = wp.cw_mul(hi, inv_d) - oid
    t_near = wp.max(wp.max(wp.min(a[0], b[0]), wp.min(a[1], b[1])), wp.max(wp.min(a[2], b[2]), t0))
    t_far = wp.min(wp.min(wp.max(a[0], b[0]), wp.max(a[1], b[1])), wp.min(wp.max(a[2], b[2]), t1))
    return wp.where(t_near <= t_far, t_near, 3.0e38)
