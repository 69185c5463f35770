"""The points and lights stage 2 of the anisotropic fit trains on (refine.py).

Points: every table node plus random lobes drawn as the benchmark draws them. Lights:
POLYGONS_PER_POINT random polygons per point with their float64 lobe integrals
(polygons.polygon_targets), the longest part of a GPU fit; `start_training_lights` computes
them in a child process while stage 1 runs, and `training_lights` caches them in a .npz.
"""

import atexit
import hashlib
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from . import grid
from .polygons import LOW_ALPHA_EXTRA_LOG2, polygon_targets

POLYGONS_PER_POINT = 64  # training lights drawn per stage-2 point (about 1/3 are kept) ...
POLYGON_SAMPLES_LOG2 = 8  # ... each integrated with 2 x 2^this MIS samples
POLYGON_SEED_OFFSET = 1000  # their seed: stage 2's + this, far from the benchmark's 3 and 4


def refinement_points(n_random: int, seed: int, n: int = grid.ANISO_N):
    """All nodes plus n_random points uniform in (roughness_x, lambda, t, phi_v / (pi/2)) (the
    benchmark's lobes, grid.benchmark_alphas, whatever the table's alpha axis)."""
    u = np.arange(n) / (n - 1)
    rx, lam, t, ph = [a.ravel() for a in np.meshgrid(u, u, u, u, indexing="ij")]
    ax, ay = grid.aniso_alphas(rx, lam)
    r = np.random.default_rng(seed).random((4, n_random))
    bx, by = grid.benchmark_alphas(r[0], r[1])
    ax, ay, t, ph = np.concatenate([ax, bx]), np.concatenate([ay, by]), np.concatenate([t, r[2]]), np.concatenate([ph, r[3]])
    return grid.view_dir(grid.cos_from_t(t), ph * np.pi / 2), ax, ay


def _lights_key(wo, ax, ay, seed: int) -> str:
    """What the training lights of these points and settings are drawn from, as a hash."""
    arrays = b"".join(np.ascontiguousarray(a, np.float64).tobytes() for a in (wo, ax, ay))
    settings = (POLYGONS_PER_POINT, seed + POLYGON_SEED_OFFSET, POLYGON_SAMPLES_LOG2, LOW_ALPHA_EXTRA_LOG2)
    return hashlib.sha1(arrays + repr(settings).encode()).hexdigest()


def training_lights(wo, ax, ay, seed: int, device: str, cache=None, workers: int | None = None):
    """The training lights of the irradiance term (polygons.polygon_targets) as numpy arrays.
    With `cache` (a .npz path) they are read from it if it holds the lights of these points and
    settings, else computed and written there: stage-2 experiments then skip their integrals."""
    key = _lights_key(wo, ax, ay, seed)
    if cache is not None and Path(cache).exists():
        with np.load(cache) as f:
            if str(f["key"]) != key:
                raise ValueError(f"targets cache {cache}: its lights are for other points or settings "
                                 f"(key {str(f['key'])[:12]}, these {key[:12]})")
            return f["idx"], f["poly"], f["share"]
    lights = polygon_targets(wo, ax, ay, POLYGONS_PER_POINT, seed + POLYGON_SEED_OFFSET, POLYGON_SAMPLES_LOG2,
                             device=device, workers=workers)
    if cache is not None:
        np.savez(cache, key=np.array(key), idx=lights[0], poly=lights[1], share=lights[2])
    return lights


def write_training_lights(cache: str, n_random: int, seed: int, n: int, device: str, alpha_power: float,
                          lambda_power: float, workers: int | None = None) -> None:
    """training_lights of refine_table's default points into `cache`: what `start_training_lights`
    runs in a child process."""
    start = time.perf_counter()
    grid.ANISO_POWER, grid.LAMBDA_POWER = alpha_power, lambda_power
    training_lights(*refinement_points(n_random, seed, n), seed, device, cache, workers)
    Path(cache).with_suffix(".seconds").write_text(f"{time.perf_counter() - start:.1f}")


def start_training_lights(cache: Path, n_random: int, seed: int, n: int, device: str) -> subprocess.Popen:
    """Draws and integrates stage 2's training lights in a child process while stage 1 runs on a
    GPU: the integrals are float64 numpy on the CPU cores (the longest part of a GPU fit), and a
    process of their own keeps their threads off the GIL that stage 1's kernel launches need.
    A child process started by command, not multiprocessing, needs no main guard in the caller."""
    workers = max(1, (os.cpu_count() or 2) - 1)  # one core for stage 1's launches
    args = (str(cache), n_random, seed, n, device, grid.ANISO_POWER, grid.LAMBDA_POWER, workers)
    code = f"from warp_ltc.fit.training_lights import write_training_lights; write_training_lights(*{args!r})"
    env = dict(os.environ)  # the child imports this package from where the parent did
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(Path(__file__).resolve().parents[2]), env.get("PYTHONPATH")]))
    with open(Path(cache).with_suffix(".log"), "w") as log:  # the child keeps its own handle
        proc = subprocess.Popen([sys.executable, "-c", code], stdout=log, stderr=subprocess.STDOUT, env=env)
    atexit.register(proc.kill)  # a fit that fails or is interrupted leaves no child running (no-op once done)
    return proc


def finish_training_lights(proc: subprocess.Popen, cache: Path) -> float:
    """Waits for start_training_lights' child and returns its run time in seconds; its log goes
    into the error if it failed."""
    done = Path(cache).with_suffix(".seconds")
    if proc.wait() != 0 or not done.exists():
        log = Path(cache).with_suffix(".log")
        tail = log.read_text()[-2000:] if log.exists() else ""
        raise RuntimeError(f"stage 2's training lights (child process, exit {proc.returncode}) failed:\n{tail}")
    return float(done.read_text())
