"""A torch.profiler timeline of hair-neural's online loop on a GPU: per-stream kernel busy time,
the host's issue time and the idle gaps, so that a change to the loop's scheduling is measured
rather than guessed. Usage (GPU machine, job.sh's PYTHONPATH):
    python benchmarks/gpu/jobs/profile_neural.py SCENE SPP K AHEAD...
Writes $OUT/profile_<scene>_k<K>_a<AHEAD>.json.gz (Chrome trace) and prints a summary per run."""
from __future__ import annotations

import collections
import gzip
import json
import os
import sys
import time

import torch
import warp as wp

import usd_scenes
import warp_hair.online as online
from usd_scenes.render import RenderOptions, render_with_stats


DEVICE = os.environ.get("PROFILE_DEVICE", "cuda:0")
RES = int(os.environ.get("PROFILE_RES", "512"))


def summarise(path: str, wall: float) -> dict:
    ev = json.load(gzip.open(path))["traceEvents"]
    kern = [e for e in ev if e.get("cat") == "kernel"]
    if not kern:  # a CPU run: nothing on a device timeline
        return {"wall_ms": wall * 1e3, "kernels": 0}
    t0 = min(e["ts"] for e in kern)
    t1 = max(e["ts"] + e["dur"] for e in kern)
    busy = collections.defaultdict(float)
    names = collections.defaultdict(float)
    for e in kern:
        busy[e["args"].get("stream", e.get("tid"))] += e["dur"]
        names[e["name"][:60]] += e["dur"]
    # union of kernel intervals: time with at least one kernel running
    iv = sorted((e["ts"], e["ts"] + e["dur"]) for e in kern)
    cover, cur_s, cur_e = 0.0, *iv[0]
    for s, e in iv[1:]:
        if s > cur_e:
            cover += cur_e - cur_s
            cur_s, cur_e = s, e
        else:
            cur_e = max(cur_e, e)
    cover += cur_e - cur_s
    launches = [e for e in ev if e.get("cat") == "cuda_runtime" or e.get("cat") == "cuda_driver"]
    return {"wall_ms": wall * 1e3, "gpu_span_ms": (t1 - t0) / 1e3, "gpu_any_kernel_ms": cover / 1e3,
            "kernels": len(kern), "launch_calls": len(launches),
            "busy_ms_per_stream": {str(k): v / 1e3 for k, v in busy.items()},
            "top_kernels_ms": dict(sorted(((k, v / 1e3) for k, v in names.items()), key=lambda x: -x[1])[:12])}


def main() -> None:
    name, spp, k, aheads = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), [int(a) for a in sys.argv[4:]]
    scene = usd_scenes.load(f"{usd_scenes.default_scene_path().rsplit('/', 1)[0]}/{name}.usda")
    out = os.environ.get("OUT", ".")
    orig = online._loop
    state = {}

    def traced(*a, **kw):
        if not state.get("on"):
            return orig(*a, **kw)
        acts = [torch.profiler.ProfilerActivity.CPU, torch.profiler.ProfilerActivity.CUDA]
        with torch.profiler.profile(activities=acts) as prof:
            t = time.perf_counter()
            res = orig(*a, **kw)
            state["wall"] = time.perf_counter() - t
        prof.export_chrome_trace(state["path"][:-3])
        with open(state["path"][:-3], "rb") as f, gzip.open(state["path"], "wb") as g:
            g.write(f.read())
        os.remove(state["path"][:-3])
        return res

    online._loop = traced
    for ahead in aheads:
        opts = lambda s: RenderOptions(spp=s, seed=0, device=DEVICE, resolution=(RES, RES), beta=1,  # noqa: E731
                                       extra={"profile": False, "samples_per_iteration": k, "train_ahead": ahead})
        state["on"] = False
        _, st = render_with_stats(scene, "hair-neural", opts(spp))  # untimed: loads kernels, warms caches
        plain = st["seconds"]
        state.update(on=True, path=f"{out}/profile_{name}_k{k}_a{ahead}.json.gz")
        render_with_stats(scene, "hair-neural", opts(spp))
        s = summarise(state["path"], state["wall"])
        s.update(ahead=ahead, k=k, spp=spp, unprofiled_loop_s=plain)
        print(json.dumps(s, indent=1), flush=True)


if __name__ == "__main__":
    wp.init()
    main()
