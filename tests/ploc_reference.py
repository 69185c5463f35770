"""PLOC on the host in numpy: the reference that warp_hair.ploc_bvh's kernels must reproduce
bit for bit (the build that shipped before them; tests only)."""

from __future__ import annotations

import numpy as np

from warp_hair.radix_bvh import BOX_PAD, MAX_DEPTH, RadixTree, build_radix_tree, child_boxes, morton_codes


def _area(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    e = hi - lo
    return e[:, 0] * e[:, 1] + e[:, 1] * e[:, 2] + e[:, 2] * e[:, 0]


def _nearest(lo: np.ndarray, hi: np.ndarray, radius: int) -> tuple[np.ndarray, np.ndarray]:
    """Each cluster's neighbour within `radius` positions whose merged box is smallest, and
    that box's area."""
    n = len(lo)
    best = np.full(n, np.inf)
    nn = np.arange(n)
    for k in range(1, min(radius, n - 1) + 1):
        c = _area(np.minimum(lo[:-k], lo[k:]), np.maximum(hi[:-k], hi[k:]))  # pair (i, i + k)
        # Ties (equal boxes) go to the nearer neighbour and to pairs starting at even i, so that
        # they pair up in one pass instead of chaining.
        c = c * (1.0 + 1.0e-9 * (k + (np.arange(n - k) & 1)))
        fwd = c < best[:-k]
        best[:-k] = np.where(fwd, c, best[:-k])
        nn[:-k] = np.where(fwd, np.arange(k, n), nn[:-k])
        bwd = c < best[k:]
        best[k:] = np.where(bwd, c, best[k:])
        nn[k:] = np.where(bwd, np.arange(n - k), nn[k:])
    return nn, best


def build_ploc_tree_numpy(lo: np.ndarray, hi: np.ndarray, radius: int = 8) -> RadixTree:
    """Tree over the boxes [lo, hi] (n, 3); falls back to the radix tree if it would be deeper
    than the traversal stack allows."""
    n = len(lo)
    if n < 3:
        return build_radix_tree(lo, hi)
    lo64, hi64 = np.asarray(lo, np.float64), np.asarray(hi, np.float64)
    order = np.argsort(morton_codes(0.5 * (lo64 + hi64)), kind="stable")
    pad = BOX_PAD * (hi64 - lo64 + np.abs(lo64) + np.abs(hi64)).max(1, keepdims=True)
    leaf_lo, leaf_hi = (lo64 - pad)[order], (hi64 + pad)[order]
    # Clusters: their boxes and ids (c < 0: leaf -c - 1 in tree order; c >= 0: merge number c).
    c_lo, c_hi, c_id = leaf_lo.copy(), leaf_hi.copy(), -(np.arange(n) + 1)
    child = np.zeros((n - 1, 2), np.int64)
    made = 0
    while len(c_id) > 1:
        nn, cost = _nearest(c_lo, c_hi, radius)
        i = np.nonzero((nn[nn] == np.arange(len(nn))) & (np.arange(len(nn)) < nn))[0]
        if len(i) == 0:  # only ties left without a mutual pair: merge the cheapest pair
            k = int(np.argmin(cost))
            i = np.array([min(k, nn[k])])
            nn[i[0]] = max(k, nn[k])
        j = nn[i]
        new = made + np.arange(len(i))
        child[new, 0], child[new, 1] = c_id[i], c_id[j]
        made += len(i)
        c_lo[i], c_hi[i] = np.minimum(c_lo[i], c_lo[j]), np.maximum(c_hi[i], c_hi[j])
        c_id = c_id.copy()
        c_id[i] = new
        keep = np.ones(len(c_id), bool)
        keep[j] = False
        c_lo, c_hi, c_id = c_lo[keep], c_hi[keep], c_id[keep]
    tree = _relabel(child, int(c_id[0]), leaf_lo, leaf_hi, order)
    return tree if tree is not None else build_radix_tree(lo, hi)


def _relabel(child: np.ndarray, root: int, leaf_lo, leaf_hi, order) -> RadixTree | None:
    """Merge numbers -> breadth-first node ids (root 0), child boxes, and the tree's depth
    (None when deeper than the traversal stack)."""
    m = len(child)
    new_id = np.full(m, -1, np.int64)
    levels, frontier, next_id = [], np.array([root]), 0
    while len(frontier):
        new_id[frontier] = next_id + np.arange(len(frontier))
        next_id += len(frontier)
        levels.append(frontier)
        kids = child[frontier].reshape(-1)
        frontier = kids[kids >= 0]
    depth = len(levels)
    if depth > MAX_DEPTH - 1:
        return None
    out = np.zeros_like(child)
    out[new_id] = np.where(child >= 0, new_id[np.maximum(child, 0)], child)
    clo, chi = child_boxes(out, [new_id[ids] for ids in levels], leaf_lo, leaf_hi)
    return RadixTree(out.astype(np.int32), clo, chi, order, 0, depth)
