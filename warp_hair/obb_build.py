"""Oriented child boxes for the fibres' tree (after Woop et al. 2014, "Exploiting Local
Orientation Similarity for Efficient Ray Traversal of Hair and Fur").

A bundle of parallel fibres running diagonally fills its axis-aligned box badly; a box aligned
with the fibres is tight. Each internal node gets one frame for both of its children: the
eigenvectors of its subtree's summed t t^T (t: segment directions, so opposite directions
agree). Both child boxes are bounds in that frame of every capsule below them (end points +-
radius along each axis); a node keeps the frame where the two boxes' surface area beats the
axis-aligned boxes', else the identity. One frame per node, not per child, lets a traversal
step turn the ray once and then run two ordinary slab tests (curves.child_entries); on the
fibres of RESULTS.md it costs 3 % of the longest-ray iterations that per-child frames save.

Four kernels on the tree's device: the tensors (each leaf adds its t t^T to every node above
it), the frames (wp.eig3), the bounds (each leaf widens every child box above it, float
atomics) and the choice, which writes the node records. Boxes are padded by radix_bvh.BOX_PAD of
their extent and position, which covers the float32 rounding of the bounds and of the test.
"""

import numpy as np
import warp as wp

from .radix_bvh import BOX_PAD, EMPTY


@wp.struct
class CurveNode:
    """An internal node of the fibres' tree, packed in one 64-byte record (curves.fetch_node reads
    it in four 16-byte loads): the node's frame as a quaternion in four int16 (`frame_from_quat`;
    the identity where axis-aligned boxes are smaller), the child ids, and both child boxes in
    that frame."""
    quat: wp.vec2i  # x | y << 16, z | w << 16: components times QUAT_SCALE
    child: wp.vec2i
    lo_l: wp.vec3
    hi_l: wp.vec3
    lo_r: wp.vec3
    hi_r: wp.vec3


QUAT_SCALE = wp.constant(32767.0)
QUAT_STEP = wp.constant(1.0 / 32767.0)  # a product, not a division: fast_math would round it differently


@wp.func
def frame_from_quat(qi: wp.vec2i) -> wp.mat33:
    """The frame's rows from a packed quaternion, in products and sums only, so that the builder
    (which bounds the boxes in this very matrix) and the traversal agree to rounding. A quantized
    quaternion is not quite unit: the map is then a rotation times |q|^2 plus a small shear, still
    linear, so slab tests in it give the ray's own t."""
    x = float((qi[0] << 16) >> 16) * QUAT_STEP
    y = float(qi[0] >> 16) * QUAT_STEP
    z = float((qi[1] << 16) >> 16) * QUAT_STEP
    w = float(qi[1] >> 16) * QUAT_STEP
    return wp.mat33(1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y + w * z), 2.0 * (x * z - w * y),
                    2.0 * (x * y - w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z + w * x),
                    2.0 * (x * z + w * y), 2.0 * (y * z - w * x), 1.0 - 2.0 * (x * x + y * y))


@wp.func
def quat_of_frame(F: wp.mat33) -> wp.vec2i:
    """The packed quaternion whose frame_from_quat is the rotation F (rows: the frame's axes)."""
    q = wp.normalize(wp.quat_from_matrix(wp.transpose(F)))
    s = wp.where(q[3] < 0.0, -QUAT_SCALE, QUAT_SCALE)
    c = wp.vec4i(int(wp.round(q[0] * s)), int(wp.round(q[1] * s)), int(wp.round(q[2] * s)), int(wp.round(q[3] * s)))
    return wp.vec2i((c[0] & 0xFFFF) | (c[1] << 16), (c[2] & 0xFFFF) | (c[3] << 16))


IDENTITY_QUAT = wp.constant(wp.vec2i(0, 32767 << 16))


@wp.func
def frame_rows(r1: wp.vec3, r2: wp.vec3) -> wp.mat33:
    """Rows r1, r2 and r1 x r2."""
    r3 = wp.cross(r1, r2)
    return wp.mat33(r1[0], r1[1], r1[2], r2[0], r2[1], r2[2], r3[0], r3[1], r3[2])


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
    t = wp.vec3d(wp.float64(b[i][0] - a[i][0]), wp.float64(b[i][1] - a[i][1]), wp.float64(b[i][2] - a[i][2]))
    node = p
    while node != EMPTY:
        for r in range(3):
            for c in range(3):
                wp.atomic_add(S, node, 3 * r + c, t[r] * t[c])
        node = parent[node]


@wp.kernel(enable_backward=False)
def frame_kernel(S: wp.array2d[wp.float64], quats: wp.array[wp.vec2i], frames: wp.array[wp.mat33]):
    k = wp.tid()
    A = wp.mat33d(S[k, 0], S[k, 1], S[k, 2], S[k, 3], S[k, 4], S[k, 5], S[k, 6], S[k, 7], S[k, 8])
    Q, d = wp.eig3(A)
    r1 = wp.normalize(wp.vec3(float(Q[0, 0]), float(Q[1, 0]), float(Q[2, 0])))
    r2 = wp.vec3(float(Q[0, 1]), float(Q[1, 1]), float(Q[2, 1]))
    r2 = wp.normalize(r2 - wp.dot(r2, r1) * r1)
    quats[k] = quat_of_frame(frame_rows(r1, r2))
    frames[k] = frame_from_quat(quats[k])  # the quantized frame, which the boxes must bound in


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
        F = frames[slot // 2]
        q0 = F * p0
        q1 = F * p1
        for k in range(3):
            rr = r * wp.length(wp.vec3(F[k, 0], F[k, 1], F[k, 2]))
            wp.atomic_min(lo, slot, k, wp.min(q0[k], q1[k]) - rr)
            wp.atomic_max(hi, slot, k, wp.max(q0[k], q1[k]) + rr)
        slot = slot_above(child, parent, node)
        node = parent[node]


@wp.func
def half_area(e: wp.vec3) -> float:
    return e[0] * e[1] + e[1] * e[2] + e[2] * e[0]


@wp.func
def padded(lo: wp.vec3, hi: wp.vec3) -> wp.vec3:
    return wp.vec3(BOX_PAD * wp.max(wp.abs(lo) + wp.abs(hi) + (hi - lo)))


@wp.kernel(enable_backward=False)
def choose_kernel(quats: wp.array[wp.vec2i], lo: wp.array2d[float], hi: wp.array2d[float],
                  box_lo: wp.array[wp.vec3], box_hi: wp.array[wp.vec3], child: wp.array[wp.vec2i],
                  nodes: wp.array[CurveNode], oriented: wp.array[int]):
    """Per node: its frame and the boxes in it where their area is smaller than the axis-aligned ones'."""
    k = wp.tid()
    ll = wp.vec3(lo[2 * k, 0], lo[2 * k, 1], lo[2 * k, 2])
    lh = wp.vec3(hi[2 * k, 0], hi[2 * k, 1], hi[2 * k, 2])
    rl = wp.vec3(lo[2 * k + 1, 0], lo[2 * k + 1, 1], lo[2 * k + 1, 2])
    rh = wp.vec3(hi[2 * k + 1, 0], hi[2 * k + 1, 1], hi[2 * k + 1, 2])
    nd = CurveNode()
    nd.child = child[k]
    use = half_area(lh - ll) + half_area(rh - rl) < half_area(box_hi[2 * k] - box_lo[2 * k]) + half_area(box_hi[2 * k + 1] - box_lo[2 * k + 1])
    if use:
        nd.quat = quats[k]
        pl = padded(ll, lh)
        pr = padded(rl, rh)
        nd.lo_l = ll - pl
        nd.hi_l = lh + pl
        nd.lo_r = rl - pr
        nd.hi_r = rh + pr
    else:
        nd.quat = IDENTITY_QUAT
        nd.lo_l = box_lo[2 * k]
        nd.hi_l = box_hi[2 * k]
        nd.lo_r = box_lo[2 * k + 1]
        nd.hi_r = box_hi[2 * k + 1]
    nodes[k] = nd
    oriented[k] = wp.where(use, 1, 0)


def oriented_nodes(child: np.ndarray, box_lo: np.ndarray, box_hi: np.ndarray, a: wp.array, b: wp.array,
                   parent: wp.array, leaf_parent: wp.array, nodes: wp.array) -> float:
    """Fill `nodes` (CurveNode, one per internal node) for the tree `child` (radix_bvh layout, with
    its axis-aligned child boxes box_lo / box_hi) over the segments a, b (curves.CurveBVH: start
    and end with their radii, in leaf order) and its parent links (curves.tree_parents); returns
    the share of nodes whose frame is not the identity."""
    device = nodes.device
    n_int = len(child)
    n = a.shape[0]
    ch = wp.array(child, dtype=wp.vec2i, device=device)
    S = wp.zeros((n_int, 9), dtype=wp.float64, device=device)
    wp.launch(tensor_kernel, n, [ch, parent, leaf_parent, a, b, S], device=device)
    quats = wp.empty(n_int, dtype=wp.vec2i, device=device)
    frames = wp.empty(n_int, dtype=wp.mat33, device=device)
    wp.launch(frame_kernel, n_int, [S, quats, frames], device=device)
    lo = wp.full((2 * n_int, 3), 3.0e38, dtype=float, device=device)
    hi = wp.full((2 * n_int, 3), -3.0e38, dtype=float, device=device)
    wp.launch(bounds_kernel, n, [ch, parent, leaf_parent, a, b, frames, lo, hi], device=device)
    oriented = wp.empty(n_int, dtype=int, device=device)
    wp.launch(choose_kernel, n_int, [quats, lo, hi, wp.array(box_lo, dtype=wp.vec3, device=device),
                                     wp.array(box_hi, dtype=wp.vec3, device=device), ch, nodes, oriented], device=device)
    return float(oriented.numpy().mean())
