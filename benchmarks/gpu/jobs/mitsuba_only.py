"""Mitsuba alone in its process (no hair-pt / hair-neural work beside it: Dr.Jit aborted on dense
hair in the shared process, RESULTS.md "Mitsuba 3 side by side"), timed against a hair-pt
reference .npy, records to $OUT/mitsuba_only_<scene>.json.

    python benchmarks/gpu/jobs/mitsuba_only.py hair_dense ref.npy 512 1024
"""
import json, os, sys, time
import numpy as np
import usd_scenes
from benchmarks.metrics import rel_mse, bias
from benchmarks.peers import import_mitsuba, mitsuba as pm
from warp_hair.methods import hair_depth
from usd_scenes.render import RenderOptions
mi = import_mitsuba()
name, ref = sys.argv[1], np.load(sys.argv[2])
data = usd_scenes.default_scene_path().rsplit("/", 1)[0]
t = time.perf_counter(); scene = usd_scenes.load(f"{data}/{name}.usda")
s = mi.load_dict(pm.convert(scene, 512, 512)); print(name, "load+convert", round(time.perf_counter() - t, 1), "s", mi.variant(), flush=True)
integ = mi.load_dict(pm.integrator(hair_depth(RenderOptions(spp=1))))
pm.render(s, 16, 99, integ)
rows = []
for spp in map(int, sys.argv[3:]):
    t = time.perf_counter(); img = pm.render(s, spp, 0, integ); dt = time.perf_counter() - t
    rows.append({"spp": spp, "seconds": dt, "relmse": rel_mse(img, ref), "bias": bias(img, ref)})
    print(rows[-1], flush=True)
    json.dump({"scene": name, "variant": mi.variant(), "rows": rows}, open(os.path.join(os.environ["OUT"], f"mitsuba_only_{name}.json"), "w"))
