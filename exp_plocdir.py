"""Session-27 experiment (not shipped): PLOC merge cost weighted by 1 + w (1 - |cos|) of the two
clusters' mean fibre directions (WARP_PBR_PLOC_DIR_WEIGHT=w); counts exit-ray loop iterations
(closest and any hit, from the root) against w = 0 on the CPU.  python exp_plocdir.py STRANDS RES"""
import sys

import numpy as np
import warp as wp

import warp_hair.curves as curves
from benchmarks.hair_pt import hair_scene
from exp_local_first import exit_rays
from warp_hair.curves import CurveBVH, curves_to_segments, split_long_segments
from warp_hair.ploc_bvh import build_ploc_tree
from warp_ltc.camera import camera_data

strands, res = int(sys.argv[1]), int(sys.argv[2])
scene = hair_scene(strands, "straight")
seg = split_long_segments(curves_to_segments(scene.curves), 8.0)
dirs = (seg.p1 - seg.p0).astype(np.float64)
dirs /= np.maximum(np.linalg.norm(dirs, axis=1, keepdims=True), 1e-30)
curves.TREE_BUILDERS["ploc"] = lambda lo, hi, device=None: build_ploc_tree(lo, hi, device=device, dirs=dirs)
bvh = CurveBVH(seg, "cpu", None)
cam = camera_data(scene.camera, res, res)
n = res * res
anc = wp.zeros(n, dtype=int, device="cpu")
rng = np.random.default_rng(0)
perm = None
for any_hit in (0, 1):
    o = [wp.zeros(n, dtype=t, device="cpu") for t in (int, float, int, int)]
    wp.launch(exit_rays, n, [bvh.geometry, anc, 0, any_hit, cam, res, res, *o], device="cpu")
    seg_, t, it, ref = (x.numpy() for x in o)
    m = it >= 0
    its = it[m]
    if perm is None:
        perm = np.random.default_rng(0).permutation(len(its))
    its = its[perm[: len(its)]] if len(perm) == len(its) else its
    k = len(its) // 32 * 32
    print(f"{'any' if any_hit else 'closest'}: depth {bvh.depth}, oriented {bvh.oriented_share:.3f}, rays {m.sum()}, "
          f"mean {its.mean():.1f}, longest of 32 {its[:k].reshape(-1, 32).max(1).mean():.1f}", flush=True)
