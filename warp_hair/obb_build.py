"""Oriented child boxes for the fibres' tree (Woop et al. 2014, "Exploiting Local Orientation
Similarity for Efficient Ray Traversal of Hair and Fur").

A bundle of parallel fibres running diagonally fills its axis-aligned box badly; a box aligned
with the fibres is tight. Each child slot of the tree (2k + side) gets the box aligned with the
eigenvectors of its subtree's summed t t^T (t: segment directions, so opposite directions
agree), bounding every capsule below it exactly (end points +- radius along each axis), and
keeps it where its surface area beats the slot's axis-aligned box. Both kinds are stored alike:
the three rows of the affine map that takes the box to the unit cube (curves.obb_entry).

Four kernels on the tree's device: the tensors (each leaf adds its t t^T to every slot above
it), the frames (wp.eig3), the bounds (each leaf widens every slot above it, float atomics) and
the choice. Boxes are padded by radix_bvh.BOX_PAD of their extent and position, which covers the
float32 rounding of the bounds and of the slab test.
"""

import numpy as np
import warp as wp

from .radix_bvh import BOX_PAD, EMPTY


@wp.func
def slot_above(child: wp.array[wp.vec2i], parent: wp.array[int], node: int) -> int:
    """The slot (2 k + side) that holds internal node `node` in its parent k, or -1 at the root."""
    p = parent[node]
    if p == EMPTY:
        return -1
    return 2 * p + wp.where(child[p][0] == node, 0, 1)


@wp.kernel(enable_backward=False)
def tensor_kernel(child: wp.array[wp.vec2i], parent: wp.array[int], leaf_parent: wp.array[int],
                  a: wp.array[wp.vec4], b: wp.array[wp.vec4], S: wp.array2d[wp.float64]):
    i = wp.tid()
    p = leaf_parent[i]
    if p == EMPTY:
        return
    t = wp.vec3d(wp.float64(b[i][0] - a[i][0]), wp.float64(b[i][1] - a[i][1]), wp.float64(b[i][2] - a[i][2]))
    slot = 2 * p + wp.where(child[p][0] == -i - 1, 0, 1)
    node = p
    while slot >= 0:
        for r in range(3):
            for c in range(3):
                wp.atomic_add(S, slot, 3 * r + c, t[r] * t[c])
        slot = slot_above(child, parent, node)
        node = parent[node]


@wp.kernel(enable_backward=False)
def frame_kernel(S: wp.array2d[wp.float64], frames: wp.array[wp.mat33]):
    k = wp.tid()
    A = wp.mat33d(S[k, 0], S[k, 1], S[k, 2], S[k, 3], S[k, 4], S[k, 5], S[k, 6], S[k, 7], S[k, 8])
    Q, d = wp.eig3(A)
    frames[k] = wp.mat33(wp.transpose(Q))  # rows: the axes


@wp.kernel(enable_backward=False)
def bounds_kernel(child: wp.array[wp.vec2i], parent: wp.array[int], leaf_parent: wp.array[int],
                  a: wp.array[wp.vec4], b: wp.array[wp.vec4], frames: wp.array[wp.mat33],
                  lo: wp.array2d[float], hi: wp.array2d[float]):
    i = wp.tid()
    p = leaf_parent[i]
    if p == EMPTY:
        return
    p0 = wp.vec3(a[i][0], a[i][1], a[i][2])
    p1 = wp.vec3(b[i][0], b[i][1], b[i][2])
    r = wp.max(a[i][3], b[i][3])
    slot = 2 * p + wp.where(child[p][0] == -i - 1, 0, 1)
    node = p
    while slot >= 0:
        F = frames[slot]
        for k in range(3):
            e = wp.vec3(F[k, 0], F[k, 1], F[k, 2])
            q0 = wp.dot(e, p0)
            q1 = wp.dot(e, p1)
            rr = r * wp.length(e)
            wp.atomic_min(lo, slot, k, wp.min(q0, q1) - rr)
            wp.atomic_max(hi, slot, k, wp.max(q0, q1) + rr)
        slot = slot_above(child, parent, node)
        node = parent[node]


@wp.func
def unit_cube_rows(F: wp.mat33, lo: wp.vec3, hi: wp.vec3, k: int) -> wp.vec4:
    """Row k of the affine map that takes the box [lo, hi] in frame F to [0, 1]^3, padded."""
    pad = BOX_PAD * wp.max(wp.abs(lo) + wp.abs(hi) + (hi - lo))
    l = lo[k] - pad
    ext = hi[k] + pad - l
    return wp.vec4(F[k, 0] / ext, F[k, 1] / ext, F[k, 2] / ext, -l / ext)


@wp.func
def half_area(e: wp.vec3) -> float:
    return e[0] * e[1] + e[1] * e[2] + e[2] * e[0]


@wp.kernel(enable_backward=False)
def choose_kernel(frames: wp.array[wp.mat33], lo: wp.array2d[float], hi: wp.array2d[float],
                  box_lo: wp.array[wp.vec3], box_hi: wp.array[wp.vec3], rows: wp.array2d[wp.vec4], oriented: wp.array[int]):
    """Per slot: the oriented box where its area is smaller than the axis-aligned one's."""
    s = wp.tid()
    olo = wp.vec3(lo[s, 0], lo[s, 1], lo[s, 2])
    ohi = wp.vec3(hi[s, 0], hi[s, 1], hi[s, 2])
    F = frames[s]
    blo = box_lo[s]
    bhi = box_hi[s]
    use = half_area(ohi - olo) < half_area(bhi - blo)
    if not use:
        F = wp.identity(3, float)
        olo = blo
        ohi = bhi
    oriented[s] = wp.where(use, 1, 0)
    for k in range(3):
        rows[s, k] = unit_cube_rows(F, olo, ohi, k)


def oriented_rows(child: np.ndarray, box_lo: np.ndarray, box_hi: np.ndarray, a: wp.array, b: wp.array,
                  parent: wp.array, leaf_parent: wp.array, device) -> tuple[wp.array, float]:
    """(rows (slots, 3) vec4, share of slots oriented) for the tree `child` (radix_bvh layout, with
    its axis-aligned child boxes box_lo / box_hi) over the segments a, b (curves.CurveBVH: start
    and end with their radii, in leaf order) and its parent links (curves.tree_parents)."""
    n_slots = 2 * len(child)
    n = a.shape[0]
    ch = wp.array(child, dtype=wp.vec2i, device=device)
    S = wp.zeros((n_slots, 9), dtype=wp.float64, device=device)
    wp.launch(tensor_kernel, n, [ch, parent, leaf_parent, a, b, S], device=device)
    frames = wp.empty(n_slots, dtype=wp.mat33, device=device)
    wp.launch(frame_kernel, n_slots, [S, frames], device=device)
    lo = wp.full((n_slots, 3), 3.0e38, dtype=float, device=device)
    hi = wp.full((n_slots, 3), -3.0e38, dtype=float, device=device)
    wp.launch(bounds_kernel, n, [ch, parent, leaf_parent, a, b, frames, lo, hi], device=device)
    rows = wp.empty((n_slots, 3), dtype=wp.vec4, device=device)
    oriented = wp.empty(n_slots, dtype=int, device=device)
    wp.launch(choose_kernel, n_slots, [frames, lo, hi, wp.array(box_lo, dtype=wp.vec3, device=device),
                                       wp.array(box_hi, dtype=wp.vec3, device=device), rows, oriented], device=device)
    return rows, float(oriented.numpy().mean())
