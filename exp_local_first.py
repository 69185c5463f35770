"""Session-27 experiment (not shipped): rays leaving a fibre searched first within the subtree of
their leaf's ancestor H levels up, then from the root with that subtree skipped (one loop, the
interval already shrunk by the local hit). Counts loop iterations per exit ray on the CPU against
the root start, and checks that every hit is the same.

    python exp_local_first.py STRANDS RES H [H ...]
"""
import sys

import numpy as np
import warp as wp

from benchmarks.hair_pt import hair_scene
from warp_hair.curves import (CurveBVH, CurveGeometry, child_entries, curves_closest_hit, curves_to_segments,
                              fetch_node, leaving_strand, segment_entry, tree_parents)
from warp_hair.radix_bvh import EMPTY, EntryStack, NodeStack
from warp_ltc.camera import CameraData, camera_data, camera_ray_dir

wp.init()


@wp.func
def counted_closest(g: CurveGeometry, anc: int, any_hit: int, o: wp.vec3, d: wp.vec3, t_max: float,
                    start_seg: int, ignore_t: float):
    t_hit = t_max
    s_hit = int(-1)
    stack = NodeStack()
    entry = EntryStack()
    sp = int(0)
    ignore_strand = leaving_strand(g, start_seg)
    local = wp.where(anc != g.root, 1, 0)
    node = anc
    skip = int(EMPTY)
    iters = int(0)
    while node != EMPTY:
        iters += 1
        if node < 0:
            s = -node - 1
            t = segment_entry(g, s, o, d)[0]
            if t >= 0.0 and t < t_hit and (t >= ignore_t or g.strand[s] != ignore_strand):
                t_hit = t
                s_hit = s
                if any_hit != 0:
                    return s_hit, t_hit, iters
            node = EMPTY
        else:
            nd = fetch_node(g, node)
            c = nd.child
            te = child_entries(nd, o, d, 0.0, t_hit)
            tl = wp.where(c[0] == skip, 3.0e38, te[0])
            tr = wp.where(c[1] == skip, 3.0e38, te[1])
            left_first = tl <= tr
            stack[sp] = wp.where(left_first, c[1], c[0])
            entry[sp] = wp.max(tl, tr)
            sp += wp.where(wp.max(tl, tr) < 3.0e38, 1, 0)
            node = wp.where(wp.min(tl, tr) < 3.0e38, wp.where(left_first, c[0], c[1]), EMPTY)
        while node == EMPTY and sp > 0:
            sp -= 1
            if entry[sp] < t_hit:
                node = stack[sp]
        if node == EMPTY and local != 0:
            local = 0
            skip = anc
            node = g.root
    return s_hit, t_hit, iters


@wp.kernel
def exit_rays(g: CurveGeometry, anc: wp.array[int], use_anc: int, any_hit: int, cam: CameraData, width: int, height: int,
              out_seg: wp.array[int], out_t: wp.array[float], out_it: wp.array[int], ref_seg: wp.array[int]):
    pix = wp.tid()
    out_it[pix] = -1
    d = camera_ray_dir(cam, float(pix % width) + 0.5, float(pix // width) + 0.5, width, height)
    h = curves_closest_hit(g, cam.origin, d, 0.0, 1.0e30, -1, 0.0)
    if h.seg < 0:
        return
    rng = wp.rand_init(17, pix)
    w = wp.sample_unit_sphere_surface(rng)
    a = wp.where(use_anc != 0, anc[h.seg], g.root)
    s, t, it = counted_closest(g, a, any_hit, h.axis, w, 1.0e30, h.seg, 2.0 * h.radius)
    out_seg[pix] = s
    out_t[pix] = t
    out_it[pix] = it
    if any_hit == 0:
        ref_seg[pix] = curves_closest_hit(g, h.axis, w, 0.0, 1.0e30, h.seg, 2.0 * h.radius).seg


def ancestors(bvh: CurveBVH, height: int) -> np.ndarray:
    parent = bvh.parent.numpy()
    a = bvh.leaf_parent.numpy().astype(np.int64)
    for _ in range(height - 1):
        up = parent[a]
        a = np.where(up == int(EMPTY), a, up)
    return a.astype(np.int32)


def main():
    strands, res = int(sys.argv[1]), int(sys.argv[2])
    heights = [int(x) for x in sys.argv[3:]]
    scene = hair_scene(strands, "straight")
    bvh = CurveBVH(curves_to_segments(scene.curves), "cpu", 8.0)
    cam = camera_data(scene.camera, res, res)
    n = res * res
    rng = np.random.default_rng(0)
    for any_hit in (0, 1):
        base = None
        for h in [0] + heights:
            anc = wp.array(ancestors(bvh, max(h, 1)), dtype=int, device="cpu")
            o = [wp.zeros(n, dtype=t, device="cpu") for t in (int, float, int, int)]
            wp.launch(exit_rays, n, [bvh.geometry, anc, int(h > 0), any_hit, cam, res, res, *o], device="cpu")
            seg, t, it, ref = (x.numpy() for x in o)
            m = it >= 0
            if base is None:
                base = (seg[m], t[m])
                perm = rng.permutation(int(m.sum()))
            same = np.array_equal(seg[m] >= 0, base[0] >= 0) if any_hit else np.array_equal(seg[m], base[0])
            if not any_hit:
                same = same and np.array_equal(seg[m], ref[m])
            its = it[m][perm]
            k = len(its) // 32 * 32
            longest = its[:k].reshape(-1, 32).max(1).mean()
            print(f"{'any' if any_hit else 'closest'} hit, H={h}: rays {m.sum()}, iterations mean {its.mean():.1f}, "
                  f"p90 {np.percentile(its, 90):.0f}, longest of 32 {longest:.1f}, same hits {same}", flush=True)


if __name__ == "__main__":
    main()
