"""Mitsuba's render times on one bundled scene, each render in a process of its own
(benchmarks/peers/isolated.py: Dr.Jit aborted on dense hair beside hair-pt / hair-neural,
RESULTS.md "Mitsuba 3 side by side"), against a hair-pt reference .npy; records to
$OUT/mitsuba_only_<scene>.json.

    python benchmarks/gpu/jobs/mitsuba_only.py hair_dense ref.npy 512 1024
"""
import json
import os
import sys

import numpy as np

import usd_scenes
from benchmarks.metrics import bias, rel_mse
from benchmarks.peers.isolated import render_isolated
from usd_scenes.render import RenderOptions
from warp_hair.methods import hair_depth

name, ref = sys.argv[1], np.load(sys.argv[2])
scene = usd_scenes.load(f"{usd_scenes.default_scene_path().rsplit('/', 1)[0]}/{name}.usda")
rows = []
for spp in map(int, sys.argv[3:]):
    img, t = render_isolated(scene, 512, 512, spp, 0, hair_depth(RenderOptions(spp=1)))
    rows.append({"spp": spp, "seconds": t["render"], "convert_seconds": t["convert"], "relmse": rel_mse(img, ref), "bias": bias(img, ref)})
    print(rows[-1], flush=True)
    with open(os.path.join(os.environ["OUT"], f"mitsuba_only_{name}.json"), "w") as f:
        json.dump({"scene": name, "variant": t["variant"], "rows": rows}, f)
