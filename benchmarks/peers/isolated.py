"""Mitsuba in a process of its own (`extra["isolate"]` of the mitsuba-* methods).

Dr.Jit has aborted the whole process (CUDA_ERROR_ILLEGAL_ADDRESS) when it rendered dense hair
after hair-pt and hair-neural had run in it, and rendered the same scene to the end alone
(benchmarks/RESULTS.md, "Mitsuba 3 side by side"). Here the parent pickles the scene, and a
child converts it, renders a few samples untimed (Dr.Jit compiles or loads its kernels), then
times the render. An abort there costs that row, not the run.
"""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]  # the checkout, so `-m benchmarks.peers.isolated` resolves
WARMUP_SPP = 16


def render_isolated(scene, w: int, h: int, spp: int, seed: int, max_depth: int) -> tuple[np.ndarray | None, dict]:
    """(image, {"render", "convert" seconds, "variant"}) from a child process, or (None,
    {"skipped": why}) for a scene the converter cannot map (warned, as in-process); RuntimeError
    with the child's last output when it fails."""
    with tempfile.TemporaryDirectory() as d:
        with open(os.path.join(d, "job.pkl"), "wb") as f:
            pickle.dump({"scene": scene, "w": w, "h": h, "spp": spp, "seed": seed, "max_depth": max_depth}, f)
        r = subprocess.run([sys.executable, "-m", "benchmarks.peers.isolated", d], cwd=ROOT, capture_output=True, text=True)
        if r.returncode != 0 or not os.path.exists(os.path.join(d, "out.npz")):
            raise RuntimeError(f"{scene.source}: Mitsuba peer process failed (exit {r.returncode}): "
                               f"{(r.stdout + r.stderr)[-1500:]}")
        out = np.load(os.path.join(d, "out.npz"))
        if "skipped" in out:
            warnings.warn(f"{scene.source}: Mitsuba peer skipped: {out['skipped']}", stacklevel=4)
            return None, {"skipped": str(out["skipped"])}
        return out["img"], {"render": float(out["render"]), "convert": float(out["convert"]), "variant": str(out["variant"])}


def main(folder: str) -> None:
    from . import import_mitsuba
    from . import mitsuba as pm

    mi = import_mitsuba()
    with open(os.path.join(folder, "job.pkl"), "rb") as f:
        job = pickle.load(f)
    t0 = time.perf_counter()
    try:
        s = mi.load_dict(pm.convert(job["scene"], job["w"], job["h"]))
    except pm.Unmappable as e:
        np.savez(os.path.join(folder, "out.npz"), skipped=str(e))
        return
    convert = time.perf_counter() - t0
    integrator = mi.load_dict(pm.integrator(job["max_depth"]))
    pm.render(s, min(WARMUP_SPP, job["spp"]), job["seed"] + 1, integrator)  # not timed
    t0 = time.perf_counter()
    img = pm.render(s, job["spp"], job["seed"], integrator)
    np.savez(os.path.join(folder, "out.npz"), img=img, render=time.perf_counter() - t0, convert=convert, variant=mi.variant())


if __name__ == "__main__":
    main(sys.argv[1])
