"""Session-25 experiment (not shipped): would oriented child boxes (Woop et al. 2014) cut the node
visits of rays leaving a fibre? Same PLOC topology, child boxes as AABBs or as OBBs aligned with
the subtree's principal fibre direction; counts nodes and leaves per closest-hit exit ray (CPU)."""
import sys
import time

import numpy as np
import warp as wp

from benchmarks.hair_pt import hair_scene
from warp_hair.curves import CurveBVH, CurveGeometry, curves_closest_hit, curves_to_segments, split_long_segments, ray_segment, tree_parents
from warp_hair.ploc_bvh import build_ploc_tree
from warp_hair.radix_bvh import EMPTY, EntryStack, NodeStack, safe_inverse
from warp_ltc.camera import CameraData, camera_data, camera_ray_dir

wp.init()


def slot_frames(tree, seg, oriented: bool, shared: bool = False):
    """Per child slot (2 per internal node): affine rows (3 x vec4) mapping its box to [0, 1]^3."""
    n_int = len(tree.child)
    n = len(tree.order)
    parent, leaf_parent = tree_parents(tree.child, n)
    child = tree.child
    # side of each node / leaf in its parent
    node_slot = np.full(n_int, -1, np.int64)
    for s in (0, 1):
        c = child[:, s].astype(np.int64)
        k = np.arange(n_int)
        node_slot[c[c >= 0]] = 2 * k[c >= 0] + s
    leaf_slot = np.full(n, -1, np.int64)
    for s in (0, 1):
        c = child[:, s].astype(np.int64)
        k = np.arange(n_int)
        leaf_slot[-c[c < 0] - 1] = 2 * k[c < 0] + s
    p0, p1 = seg.p0.astype(np.float64), seg.p1.astype(np.float64)
    r = np.maximum(seg.r0, seg.r1).astype(np.float64)
    t = p1 - p0
    n_slots = 2 * n_int
    # climb: pairs (leaf, slot)
    pairs_leaf, pairs_slot = [], []
    cur_slot = leaf_slot.copy()
    cur_node = leaf_parent.astype(np.int64)
    leaves = np.arange(n)
    while len(leaves):
        pairs_leaf.append(leaves)
        pairs_slot.append(cur_slot)
        keep = cur_node != int(EMPTY)
        leaves, cur_node = leaves[keep], cur_node[keep]
        cur_slot = node_slot[cur_node]
        keep = cur_slot >= 0
        leaves, cur_node, cur_slot = leaves[keep], cur_node[keep], cur_slot[keep]
        cur_node = parent[cur_node].astype(np.int64)
        # cur_node is now the parent of the node whose slot is cur_slot; loop records it
    frames = np.tile(np.eye(3), (n_slots, 1, 1))
    if oriented:
        S = np.zeros((n_slots, 9))
        for L, Sl in zip(pairs_leaf, pairs_slot):
            tt = t[L]
            for a in range(3):
                for b in range(3):
                    S[:, 3 * a + b] += np.bincount(Sl, tt[:, a] * tt[:, b], minlength=n_slots)
        if shared:  # one frame per node, for both of its children: the node's whole subtree
            S = np.repeat(S[0::2] + S[1::2], 2, axis=0)
        w, v = np.linalg.eigh(S.reshape(-1, 3, 3) + 1e-30 * np.eye(3))
        frames = np.transpose(v, (0, 2, 1))  # rows = axes
    lo = np.full((n_slots, 3), np.inf)
    hi = np.full((n_slots, 3), -np.inf)
    for L, Sl in zip(pairs_leaf, pairs_slot):
        F = frames[Sl]
        q0 = np.einsum("nij,nj->ni", F, p0[L])
        q1 = np.einsum("nij,nj->ni", F, p1[L])
        for a in range(3):
            np.minimum.at(lo[:, a], Sl, np.minimum(q0[:, a], q1[:, a]) - r[L])
            np.maximum.at(hi[:, a], Sl, np.maximum(q0[:, a], q1[:, a]) + r[L])
    ext = hi - lo
    pad = 1e-6 * (np.abs(lo) + np.abs(hi) + ext).max(1, keepdims=True)
    lo -= pad
    hi += pad
    ext = hi - lo
    area = ext[:, 0] * ext[:, 1] + ext[:, 1] * ext[:, 2] + ext[:, 2] * ext[:, 0]
    rows = frames / ext[:, :, None]
    off = -lo / ext
    M = np.concatenate([rows, off[:, :, None]], 2).astype(np.float32)  # (slots, 3, 4)
    return M.reshape(-1, 4), area


@wp.func
def slot_entry(M: wp.array[wp.vec4], slot: int, o: wp.vec3, d: wp.vec3, t0: float, t1: float) -> float:
    tn = t0
    tf = t1
    for k in range(3):
        m = M[3 * slot + k]
        oo = m[0] * o[0] + m[1] * o[1] + m[2] * o[2] + m[3]
        dd = m[0] * d[0] + m[1] * d[1] + m[2] * d[2]
        inv = 1.0 / wp.where(wp.abs(dd) < 1.0e-20, wp.where(dd < 0.0, -1.0e-20, 1.0e-20), dd)
        a = (0.0 - oo) * inv
        b = (1.0 - oo) * inv
        tn = wp.max(tn, wp.min(a, b))
        tf = wp.min(tf, wp.max(a, b))
    return wp.where(tn <= tf, tn, 3.0e38)


@wp.kernel
def count_kernel(child: wp.array[wp.vec2i], M: wp.array[wp.vec4], a: wp.array[wp.vec4], b: wp.array[wp.vec4],
                 strand: wp.array[int], root: int, origins: wp.array[wp.vec3], dirs: wp.array[wp.vec3],
                 start: wp.array[int], ign: wp.array[float], any_hit: int, out: wp.array[wp.vec3]):
    i = wp.tid()
    o = origins[i]
    d = dirs[i]
    ignore_t = ign[i]
    ignore_strand = strand[start[i]]
    best_t = float(1.0e30)
    stack = NodeStack()
    entry = EntryStack()
    sp = int(0)
    node = root
    nodes = int(0)
    leaves = int(0)
    while node != EMPTY:
        if node < 0:
            s = -node - 1
            leaves += 1
            pa = a[s]
            pb = b[s]
            r = ray_segment(o, d, wp.vec3(pa[0], pa[1], pa[2]), wp.vec3(pb[0], pb[1], pb[2]), pa[3], pb[3])
            if r[0] >= 0.0 and r[0] < best_t and (r[0] >= ignore_t or strand[s] != ignore_strand):
                best_t = r[0]
                if any_hit != 0:
                    break
            node = EMPTY
        else:
            nodes += 1
            c = child[node]
            tl = slot_entry(M, 2 * node, o, d, 0.0, best_t)
            tr = slot_entry(M, 2 * node + 1, o, d, 0.0, best_t)
            node = EMPTY
            if tl < 3.0e38 and tr < 3.0e38:
                near_left = tl <= tr
                stack[sp] = wp.where(near_left, c[1], c[0])
                entry[sp] = wp.where(any_hit != 0, 0.0, wp.max(tl, tr))
                sp += 1
                node = wp.where(near_left, c[0], c[1])
            elif tl < 3.0e38:
                node = c[0]
            elif tr < 3.0e38:
                node = c[1]
        while node == EMPTY and sp > 0:
            sp -= 1
            if entry[sp] < best_t:
                node = stack[sp]
    out[i] = wp.vec3(best_t, float(nodes), float(leaves))


@wp.kernel
def exit_rays(g: CurveGeometry, cam: CameraData, width: int, height: int, origins: wp.array[wp.vec3],
              dirs: wp.array[wp.vec3], strand: wp.array[int], ign: wp.array[float]):
    pix = wp.tid()
    d = camera_ray_dir(cam, float(pix % width) + 0.5, float(pix // width) + 0.5, width, height)
    h = curves_closest_hit(g, cam.origin, d, 0.0, 1.0e30, -1, 0.0)
    strand[pix] = -2
    if h.seg < 0:
        return
    rng = wp.rand_init(17, pix)
    origins[pix] = h.axis
    dirs[pix] = wp.sample_unit_sphere_surface(rng)
    strand[pix] = h.strand
    ign[pix] = 2.0 * h.radius


def run(tree, s3, M, o, d, st, ig, label, any_hit=0):
    f4 = lambda x: wp.array(x.astype(np.float32), dtype=wp.vec4)
    a = f4(np.concatenate([s3.p0, s3.r0[:, None]], 1))
    b = f4(np.concatenate([s3.p1, s3.r1[:, None]], 1))
    out = wp.empty(len(o), dtype=wp.vec3)
    args = [wp.array(tree.child, dtype=wp.vec2i), wp.array(M, dtype=wp.vec4), a, b, wp.array(s3.strand.astype(np.int32), dtype=int),
            int(tree.root), o, d, st, ig, any_hit, out]
    wp.launch(count_kernel, len(o), args)
    wp.synchronize()
    t0 = time.perf_counter()
    wp.launch(count_kernel, len(o), args)
    wp.synchronize()
    dt = time.perf_counter() - t0
    r = out.numpy()
    it = r[:, 1] + r[:, 2]
    perm = np.random.default_rng(0).permutation(len(it))
    m = len(it) // 32 * 32
    warp_max = it[perm[:m]].reshape(-1, 32).max(1).mean()
    print(f"{label}: {dt:.3f} s, {len(o) / dt / 1e6:.3f} M rays/s, nodes mean {r[:, 1].mean():.1f} p90 {np.percentile(r[:, 1], 90):.0f}, "
          f"leaves mean {r[:, 2].mean():.2f}; iterations mean {it.mean():.1f}, max of 32 (random warps) {warp_max:.1f}, max {it.max():.0f}", flush=True)
    return r


def main():
    strands = int(sys.argv[1]) if len(sys.argv) > 1 else 100000
    split = sys.argv[2] if len(sys.argv) > 2 else "8"
    res = int(sys.argv[3]) if len(sys.argv) > 3 else 96
    radius = int(sys.argv[4]) if len(sys.argv) > 4 else 8
    scene = hair_scene(strands, "straight")
    seg = curves_to_segments(scene.curves)
    if split != "none":
        seg = split_long_segments(seg, float(split))
    print("segments", len(seg.p0), flush=True)
    bvh = CurveBVH(seg, "cpu")
    cam = camera_data(scene.camera, res, res)
    n = res * res
    o, d = wp.zeros(n, dtype=wp.vec3), wp.zeros(n, dtype=wp.vec3)
    st, ig = wp.zeros(n, dtype=int), wp.zeros(n, dtype=float)
    wp.launch(exit_rays, n, [bvh.geometry, cam, res, res, o, d, st, ig])
    keep = st.numpy() >= 0
    o, d = wp.array(o.numpy()[keep], dtype=wp.vec3), wp.array(d.numpy()[keep], dtype=wp.vec3)
    st, ig = wp.array(st.numpy()[keep], dtype=int), wp.array(ig.numpy()[keep], dtype=float)
    print("exit rays", len(o), flush=True)
    r = np.maximum(seg.r0, seg.r1)[:, None]
    t0 = time.time()
    tree = build_ploc_tree(np.minimum(seg.p0, seg.p1) - r, np.maximum(seg.p0, seg.p1) + r, radius=radius, device="cpu")
    s3 = type(seg)(*(getattr(seg, f)[tree.order] for f in ("p0", "p1", "r0", "r1", "prim", "strand", "error_bound")))
    print("tree", round(time.time() - t0, 1), "s, depth", tree.depth, flush=True)
    t0 = time.time()
    Ma, area_a = slot_frames(tree, s3, False)
    Mo, area_o = slot_frames(tree, s3, True)
    print("frames", round(time.time() - t0, 1), "s; summed slot area AABB", area_a.sum(), "OBB", area_o.sum(), flush=True)
    pick = (area_o < area_a)[:, None, None]
    Mm = np.where(pick, Mo.reshape(-1, 3, 4), Ma.reshape(-1, 3, 4)).reshape(-1, 4)
    print("OBB chosen for", pick.mean(), "of slots; summed area", np.minimum(area_a, area_o).sum(), flush=True)
    ra = run(tree, s3, Ma, o, d, st, ig, "AABB")
    rm = run(tree, s3, Mm, o, d, st, ig, "OBB where smaller")
    Mn, area_n = slot_frames(tree, s3, True, shared=True)
    pick_n = np.repeat(area_n[0::2] + area_n[1::2] < area_a[0::2] + area_a[1::2], 2)[:, None, None]
    Mnn = np.where(pick_n, Mn.reshape(-1, 3, 4), Ma.reshape(-1, 3, 4)).reshape(-1, 4)
    print("shared frames: oriented nodes", pick_n.mean(), "summed area", np.where(pick_n[:, 0, 0], area_n, area_a).sum(), flush=True)
    run(tree, s3, Mnn, o, d, st, ig, "OBB, one frame per node")
    run(tree, s3, Mnn, o, d, st, ig, "OBB, one frame per node, any hit", 1)
    sa = run(tree, s3, Ma, o, d, st, ig, "AABB, any hit", 1)
    sm = run(tree, s3, Mm, o, d, st, ig, "OBB where smaller, any hit", 1)
    print("same any-hit answer:", np.mean((sa[:, 0] < 1e30) == (sm[:, 0] < 1e30)))
    same = np.abs(ra[:, 0] - rm[:, 0]) <= 1e-5 * np.maximum(1, ra[:, 0])
    print("same closest t:", same.mean())


if __name__ == "__main__":
    main()
