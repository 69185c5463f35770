"""A higher-quality build of radix_bvh's tree: PLOC (Meister and Bittner 2018), in Warp kernels.

The LBVH splits ranges of Morton order at bit boundaries, whatever the boxes' sizes. PLOC builds
bottom-up instead: the clusters (at first the leaves, in Morton order) each find, among the
`radius` neighbours either side, the one whose merged box has the least surface area; mutual
nearest neighbours merge, and the loop runs on the shorter, compacted list until one cluster is
left. Each pass is three kernels and two scans on the build's device (the CPU or the GPU that
will trace), with one small read-back for the cluster count.

Node ids count down from the last merge (the root is 0), and a node's child boxes are written
when it is made, so no bottom-up pass follows; the host then renumbers the nodes breadth-first. The result has
radix_bvh's layout (RadixTree), so the same traversal runs on it. Costs and boxes are float64,
and stored boxes are rounded to float32 once. Ties go to the nearer neighbour, and to pairs
starting at an even position, so that equal boxes pair up in one pass instead of chaining.
"""

from __future__ import annotations

import os

import numpy as np
import warp as wp

from .radix_bvh import BOX_PAD, MAX_DEPTH, RadixTree, build_radix_tree

NO_COST = wp.constant(wp.float64(1.0e308))
# Node numbering of the finished tree (`_renumber`): "breadth" (the default) or "depth" first,
# read from WARP_PBR_TREE_LAYOUT at import, for benchmarks to compare.
TREE_LAYOUT = os.environ.get("WARP_PBR_TREE_LAYOUT", "breadth")
if TREE_LAYOUT not in ("breadth", "depth"):
    raise ValueError(f"WARP_PBR_TREE_LAYOUT={TREE_LAYOUT!r}: expected 'breadth' or 'depth'")


@wp.func
def spread_bits(v: wp.int64) -> wp.int64:
    """A 21-bit integer -> every third bit of an int64 (Morton interleaving)."""
    x = v & wp.int64(0x1FFFFF)
    x = (x | (x << wp.int64(32))) & wp.int64(0x1F00000000FFFF)
    x = (x | (x << wp.int64(16))) & wp.int64(0x1F0000FF0000FF)
    x = (x | (x << wp.int64(8))) & wp.int64(0x100F00F00F00F00F)
    x = (x | (x << wp.int64(4))) & wp.int64(0x10C30C30C30C30C3)
    x = (x | (x << wp.int64(2))) & wp.int64(0x1249249249249249)
    return x


@wp.func
def merged_area(alo: wp.vec3d, ahi: wp.vec3d, blo: wp.vec3d, bhi: wp.vec3d) -> wp.float64:
    """Half the surface area of the box around both boxes (the merge cost)."""
    e = wp.max(ahi, bhi) - wp.min(alo, blo)
    return e[0] * e[1] + e[1] * e[2] + e[2] * e[0]


DIR_WEIGHT = wp.constant(wp.float64(float(os.environ.get("WARP_PBR_PLOC_DIR_WEIGHT", "0"))))


@wp.func
def alignment_weight(a: wp.vec3d, b: wp.vec3d) -> wp.float64:
    """1 + w (1 - |cos|) of the clusters' mean fibre directions (experiment: orientation-aware merge)."""
    la = wp.length(a)
    lb = wp.length(b)
    if la <= wp.float64(0.0) or lb <= wp.float64(0.0):
        return wp.float64(1.0)
    return wp.float64(1.0) + DIR_WEIGHT * (wp.float64(1.0) - wp.abs(wp.dot(a, b)) / (la * lb))


@wp.func
def tie_weight(k: int, first: int) -> wp.float64:
    """Cost factor of the pair (first, first + k): a nudge that breaks ties (module doc)."""
    return wp.float64(1.0) + wp.float64(1.0e-9) * wp.float64(k + (first & 1))


@wp.kernel(enable_backward=False)
def morton_kernel(lo: wp.array[wp.vec3d], hi: wp.array[wp.vec3d], c_min: wp.vec3d, c_ext: wp.vec3d,
                  code: wp.array[wp.int64], item: wp.array[wp.int32]):
    i = wp.tid()
    c = wp.float64(0.5) * (lo[i] + hi[i])
    q = wp.vec3l()
    for a in range(3):
        q[a] = wp.int64(wp.floor((c[a] - c_min[a]) / c_ext[a] * wp.float64(2097151.0)))
    code[i] = (spread_bits(q[0]) << wp.int64(2)) | (spread_bits(q[1]) << wp.int64(1)) | spread_bits(q[2])
    item[i] = i


@wp.kernel(enable_backward=False)
def leaf_kernel(lo: wp.array[wp.vec3d], hi: wp.array[wp.vec3d], item: wp.array[wp.int32],
                c_lo: wp.array[wp.vec3d], c_hi: wp.array[wp.vec3d], c_id: wp.array[wp.int32],
                c_height: wp.array[wp.int32], dirs: wp.array[wp.vec3d], c_dir: wp.array[wp.vec3d]):
    """Clusters = the leaves in Morton order, padded (float32 slab tests must not miss a fibre)."""
    p = wp.tid()
    a = lo[item[p]]
    b = hi[item[p]]
    pad = wp.float64(0.0)
    for k in range(3):
        pad = wp.max(pad, b[k] - a[k] + wp.abs(a[k]) + wp.abs(b[k]))
    pad *= wp.float64(BOX_PAD)
    c_lo[p] = a - wp.vec3d(pad, pad, pad)
    c_hi[p] = b + wp.vec3d(pad, pad, pad)
    c_id[p] = -(p + 1)
    c_height[p] = 0
    c_dir[p] = dirs[item[p]]


@wp.kernel(enable_backward=False)
def nearest_kernel(c_lo: wp.array[wp.vec3d], c_hi: wp.array[wp.vec3d], m: int, radius: int,
                   nn: wp.array[wp.int32], cost: wp.array[wp.float64], c_dir: wp.array[wp.vec3d]):
    """Each cluster's cheapest merge partner within `radius` positions (nearer first on ties)."""
    i = wp.tid()
    best = NO_COST
    b = i
    for k in range(1, radius + 1):
        j = i + k
        if j < m:
            c = merged_area(c_lo[i], c_hi[i], c_lo[j], c_hi[j]) * tie_weight(k, i) * alignment_weight(c_dir[i], c_dir[j])
            if c < best:
                best = c
                b = j
        j = i - k
        if j >= 0:
            c = merged_area(c_lo[j], c_hi[j], c_lo[i], c_hi[i]) * tie_weight(k, j) * alignment_weight(c_dir[j], c_dir[i])
            if c < best:
                best = c
                b = j
    nn[i] = b
    cost[i] = best


@wp.kernel(enable_backward=False)
def mark_kernel(nn: wp.array[wp.int32], merges: wp.array[wp.int32], keeps: wp.array[wp.int32]):
    """Mutual nearest neighbours merge: the first of a pair makes the node, the second goes."""
    i = wp.tid()
    j = nn[i]
    mutual = j != i and nn[j] == i
    merges[i] = wp.where(mutual and i < j, 1, 0)
    keeps[i] = wp.where(mutual and i > j, 0, 1)


@wp.kernel(enable_backward=False)
def count_kernel(merges: wp.array[wp.int32], merge_at: wp.array[wp.int32], keep_at: wp.array[wp.int32],
                 keeps: wp.array[wp.int32], m: int, out: wp.array[wp.int32]):
    out[0] = merge_at[m - 1] + merges[m - 1]
    out[1] = keep_at[m - 1] + keeps[m - 1]


@wp.kernel(enable_backward=False)
def merge_kernel(c_lo: wp.array[wp.vec3d], c_hi: wp.array[wp.vec3d], c_id: wp.array[wp.int32],
                 c_height: wp.array[wp.int32], nn: wp.array[wp.int32], merges: wp.array[wp.int32],
                 merge_at: wp.array[wp.int32], keeps: wp.array[wp.int32], keep_at: wp.array[wp.int32],
                 first_node: int, lo_out: wp.array[wp.vec3d], hi_out: wp.array[wp.vec3d],
                 id_out: wp.array[wp.int32], height_out: wp.array[wp.int32], child: wp.array[wp.vec2i],
                 box_lo: wp.array[wp.vec3], box_hi: wp.array[wp.vec3], c_dir: wp.array[wp.vec3d], dir_out: wp.array[wp.vec3d]):
    """Make this pass's nodes (ids counting down from first_node) and compact the clusters."""
    i = wp.tid()
    if keeps[i] == 0:
        return
    p = keep_at[i]
    if merges[i] == 0:
        lo_out[p] = c_lo[i]
        hi_out[p] = c_hi[i]
        id_out[p] = c_id[i]
        height_out[p] = c_height[i]
        dir_out[p] = c_dir[i]
        return
    j = nn[i]
    node = first_node - merge_at[i]
    child[node] = wp.vec2i(c_id[i], c_id[j])
    box_lo[2 * node] = wp.vec3(c_lo[i])
    box_hi[2 * node] = wp.vec3(c_hi[i])
    box_lo[2 * node + 1] = wp.vec3(c_lo[j])
    box_hi[2 * node + 1] = wp.vec3(c_hi[j])
    lo_out[p] = wp.min(c_lo[i], c_lo[j])
    hi_out[p] = wp.max(c_hi[i], c_hi[j])
    id_out[p] = node
    height_out[p] = wp.max(c_height[i], c_height[j]) + 1
    dj = c_dir[j]
    dir_out[p] = c_dir[i] + wp.where(wp.dot(c_dir[i], dj) < wp.float64(0.0), -dj, dj)


def _cheapest_pair(nn: wp.array, cost: wp.array, merges: wp.array, keeps: wp.array, m: int) -> None:
    """No mutual pair left (only exact ties chaining): merge the cheapest pair (rare; host)."""
    c, n_ = cost.numpy()[:m], nn.numpy()[:m]
    k = int(np.argmin(c))
    a, b = min(k, int(n_[k])), max(k, int(n_[k]))
    fl = np.zeros(m, np.int32)
    fl[a] = 1
    kp = np.ones(m, np.int32)
    kp[b] = 0
    n_[a] = b
    wp.copy(merges, wp.array(fl, device=merges.device), count=m)
    wp.copy(keeps, wp.array(kp, device=keeps.device), count=m)
    wp.copy(nn, wp.array(n_, dtype=wp.int32, device=nn.device), count=m)


def build_ploc_tree(lo: np.ndarray, hi: np.ndarray, radius: int = 8, device=None, dirs: np.ndarray | None = None) -> RadixTree:
    """Tree over the boxes [lo, hi] (n, 3), built on `device` (default: Warp's); falls back to
    the radix tree below 3 items or if it would be deeper than the traversal stack allows."""
    n = len(lo)
    if n < 3:
        return build_radix_tree(lo, hi)
    dev = wp.get_device(device)
    lo64, hi64 = np.ascontiguousarray(lo, np.float64), np.ascontiguousarray(hi, np.float64)
    centre = 0.5 * (lo64 + hi64)
    c_min, c_ext = centre.min(0), np.maximum(np.ptp(centre, axis=0), 1e-30)
    d_lo, d_hi = wp.array(lo64, dtype=wp.vec3d, device=dev), wp.array(hi64, dtype=wp.vec3d, device=dev)
    code, item = wp.empty(2 * n, dtype=wp.int64, device=dev), wp.empty(2 * n, dtype=wp.int32, device=dev)
    wp.launch(morton_kernel, n, [d_lo, d_hi, wp.vec3d(*c_min), wp.vec3d(*c_ext), code, item], device=dev)
    wp.utils.radix_sort_pairs(code, item, n)  # stable: equal codes keep their input order
    buf = [[wp.empty(n, dtype=t, device=dev) for t in (wp.vec3d, wp.vec3d, wp.int32, wp.int32)] for _ in range(2)]
    d_dirs = wp.array(np.zeros((n, 3)) if dirs is None else np.ascontiguousarray(dirs, np.float64), dtype=wp.vec3d, device=dev)
    cdir = [wp.empty(n, dtype=wp.vec3d, device=dev) for _ in range(2)]
    wp.launch(leaf_kernel, n, [d_lo, d_hi, item, *buf[0], d_dirs, cdir[0]], device=dev)
    nn, cost = wp.empty(n, dtype=wp.int32, device=dev), wp.empty(n, dtype=wp.float64, device=dev)
    merges, keeps, merge_at, keep_at = (wp.empty(n, dtype=wp.int32, device=dev) for _ in range(4))
    counts = wp.empty(2, dtype=wp.int32, device=dev)
    child = wp.empty(n - 1, dtype=wp.vec2i, device=dev)
    box_lo, box_hi = wp.empty(2 * (n - 1), dtype=wp.vec3, device=dev), wp.empty(2 * (n - 1), dtype=wp.vec3, device=dev)
    def positions(m):  # where each merging cluster's node and each kept cluster go
        for flags, at in ((merges, merge_at), (keeps, keep_at)):
            wp.utils.array_scan(flags[:m], at[:m], inclusive=False)

    m, made, cur = n, 0, 0
    while m > 1:
        src, dst = buf[cur], buf[1 - cur]
        wp.launch(nearest_kernel, m, [src[0], src[1], m, radius, nn, cost, cdir[cur]], device=dev)
        wp.launch(mark_kernel, m, [nn, merges, keeps], device=dev)
        positions(m)
        wp.launch(count_kernel, 1, [merges, merge_at, keep_at, keeps, m, counts], device=dev)
        made_now, m_next = (int(x) for x in counts.numpy())
        if made_now == 0:
            _cheapest_pair(nn, cost, merges, keeps, m)
            positions(m)
            made_now, m_next = 1, m - 1
        wp.launch(merge_kernel, m, [*src, nn, merges, merge_at, keeps, keep_at, n - 2 - made, *dst,
                                    child, box_lo, box_hi, cdir[cur], cdir[1 - cur]], device=dev)
        made, m, cur = made + made_now, m_next, 1 - cur
    depth = int(buf[cur][3].numpy()[0])
    if depth > MAX_DEPTH - 1:
        return build_radix_tree(lo, hi)
    return _renumber(child.numpy(), box_lo.numpy(), box_hi.numpy(), item.numpy()[:n].astype(np.int64), depth)


def _levels(child: np.ndarray) -> list[np.ndarray]:
    """The internal nodes by depth, each level in its parents' order."""
    levels, frontier = [], np.array([0])
    while len(frontier):
        levels.append(frontier)
        kids = child[frontier].reshape(-1)
        frontier = kids[kids >= 0]
    return levels


def _depth_first_ids(child: np.ndarray, levels: list[np.ndarray]) -> np.ndarray:
    """Pre-order ids: a left child right after its node, the right child after the left subtree."""
    size = np.ones(len(child), np.int64)  # internal nodes in each subtree
    below = lambda col: np.where(col >= 0, size[np.maximum(col, 0)], 0)  # noqa: E731  (0 under a leaf)
    for lv in reversed(levels):
        size[lv] += below(child[lv, 0]) + below(child[lv, 1])
    new_id = np.zeros(len(child), np.int64)
    for lv in levels:
        c = child[lv]
        first = new_id[lv] + 1
        for side, start in ((0, first), (1, first + below(c[:, 0]))):
            inner = c[:, side] >= 0
            new_id[c[inner, side]] = start[inner]
    return new_id


def _renumber(child: np.ndarray, lo: np.ndarray, hi: np.ndarray, order: np.ndarray, depth: int) -> RadixTree:
    """Renumber the nodes breadth-first (root 0, each level's nodes in their parents' order):
    the top levels, which every ray reads, then share cache lines (camera rays ~10 % faster on
    the CPU than in merge order). TREE_LAYOUT = "depth" numbers them depth-first instead, so a
    subtree's nodes lie together."""
    levels = _levels(child)
    if TREE_LAYOUT == "depth":
        new_id = _depth_first_ids(child, levels)
    else:
        new_id = np.empty(len(child), np.int64)
        new_id[np.concatenate(levels)] = np.arange(len(child))
    old = np.empty_like(new_id)
    old[new_id] = np.arange(len(child))
    out = child[old]
    out = np.where(out >= 0, new_id[np.maximum(out, 0)], out).astype(np.int32)
    boxes = lambda b: b.reshape(-1, 2, 3)[old].reshape(-1, 3)  # noqa: E731  (both child boxes move with their node)
    return RadixTree(out, boxes(lo), boxes(hi), order, 0, depth)
