"""Neural-Radiance-Caching-style baseline for hair (`--method hair-nrc`), the comparison of
KT et al. 2023: the same encoding and MLP as hair-neural, but used as a radiance cache
queried at the END of a short path and trained on radiance at EVERY path vertex.

Estimator, with the depth convention of pathtrace.py: a path cut at beta gives L' (depth
<= beta) and ends on the vertex x_{beta+1} reached by its last ray, with throughput thr.
The cache c(x, w, t) predicts the radiance the scene scatters from x towards w (depth >=
that vertex's, divided by the throughput arriving there), so
    pixel = L' + thr * c(x_{beta+1}, -d, t)
and thr * c plays the part of E. hair-neural instead asks for E itself at the primary hit
x1. Both are biased only by the network's error, and both reduce to hair-pt at beta >= depth.
On a fibre t is the tangent; on a mesh the cache gets the shading normal in that slot.

Training (each iteration, like hair-neural's loop): a fresh stratified pixel subset traces
full paths; vertex j of a path (bounce j) gives the record (x, w, t) -> E_j / thr_j, where
E_j is the path's contributions of depth > j. We take the first `train_vertices` vertices of
each path (default 4), tracing the same path once per vertex (same RNG, so the same path,
split at a different depth): simple, and the cost is visible in the "train_trace" stage.
The pixel count is cut so that pixels * vertices fits one training batch. With k samples per
iteration (samples_per_iteration) the loop batches like hair-neural's: k short paths per
pixel, k times the training pixels, one step.
"""

from __future__ import annotations

import time

import numpy as np
import torch
import warp as wp

from .neural_trace import HairTracer
from .online import (
    TRAIN_AHEAD, TRAIN_FRACTION, TRAIN_SEED_SALT, StageClock, TrainAhead, iteration_samples, loop_stream,
    training_count,
)
from .trainer import OnlineTrainer, vec3_view

TRAIN_VERTICES = 4


def render_hair_nrc(tracer: HairTracer, trainer: OnlineTrainer, spp: int, beta: int, seed: int = 0,
                    train_fraction: float = TRAIN_FRACTION, train_vertices: int = TRAIN_VERTICES,
                    profile: bool = False, samples_per_iteration: int = 1,
                    side_stream: bool = True, train_ahead: int = TRAIN_AHEAD) -> tuple[np.ndarray, dict]:
    """tracer must be built with mode=1 (MODE_NRC). Returns the (H, W, 3) mean and stats with
    the keys of render_hair_neural ("_sigma" is thr * cache); side_stream and train_ahead as there."""
    wdev = wp.get_device(tracer.device)
    # Warp's launches and torch's ops on one stream of the loop's own, no syncs (as render_hair_neural).
    with loop_stream(wdev):
        return _loop(tracer, trainer, wdev, spp, beta, seed, train_fraction, train_vertices, profile,
                     samples_per_iteration, side_stream, train_ahead)


def _loop(tracer, trainer, wdev, spp, beta, seed, train_fraction, k, profile, spi, side_stream, ahead):
    its = iteration_samples(spp, spi)
    spi = max((c for _, c in its), default=1)
    n = tracer.width * tracer.height
    m_of = lambda c: training_count(n, max(1, trainer.batch // k), train_fraction * c)  # noqa: E731
    cache = wp.zeros(n * spi, dtype=wp.vec3, device=wdev)
    acc = torch.zeros(n, 3, dtype=torch.float64, device=trainer.device)
    acc_lp, acc_sig = torch.zeros_like(acc), torch.zeros_like(acc)
    rejected = torch.zeros((), dtype=torch.int64, device=trainer.device)
    clock = StageClock(wdev, profile)
    lap = clock.lap

    cut = tracer.params(min(beta, tracer.max_depth), beta, beta)  # record the vertex the short path ends on
    full = tracer.params(tracer.max_depth, 0, -1)  # record = beta = j for copy j (trace_records_kernel)
    train_seed = (seed ^ TRAIN_SEED_SALT) & 0x7FFFFFFF
    losses = []
    t0 = time.perf_counter()
    # Training paths ahead of their step, as hair-neural's.
    ahead_q = TrainAhead(wdev, ahead, side_stream and not profile, its, n, m_of, train_seed,
                         lambda pick, s0, slot: tracer.launch(full, pick, train_seed, s0, copies=k, slot=slot))
    lap("train_trace")
    for i, (s0, c) in enumerate(its):
        ahead_q.start(i)
        lap("train_trace")
        tb = tracer.launch(cut, None, seed, s0, copies=c)
        lap("trace")
        tr, _ = ahead_q.take(i)
        losses.append(trainer.step(tr.features(), tr.residual, tr.mask))
        lap("train")
        cache_c = cache[: n * c]
        trainer.infer(tb.features(), cache_c, tb.mask)
        lap("infer")
        lp = vec3_view(tb.radiance)
        sg = vec3_view(tb.weight) * vec3_view(cache_c)
        ok = torch.isfinite(lp).all(1, keepdim=True) & torch.isfinite(sg).all(1, keepdim=True)
        rejected += (~ok).sum()
        lp, sg = (torch.where(ok, x, torch.zeros_like(x)).view(c, n, 3).sum(0) for x in (lp, sg))
        acc_lp += lp
        acc_sig += sg
        acc += lp + sg
        lap("accumulate")
    wp.synchronize_device(wdev)
    seconds = time.perf_counter() - t0
    shape = (tracer.height, tracer.width, 3)
    mean = lambda a: (a / spp).reshape(shape).float().cpu().numpy()  # noqa: E731
    stats = {
        "seconds": seconds, "spp": spp, "beta": int(beta), "train_records": m_of(1) * k, "train_pixels": m_of(1),
        "iterations": len(losses), "samples_per_iteration": spi,
        "train_vertices": k, "losses": torch.stack(losses).cpu().tolist() if losses else [],
        "nonfinite_targets": trainer.nonfinite, "rejected_samples": int(rejected.item()),
        "encoding_backend": trainer.backend, "sigma_output": trainer.model.output, "train_ahead": ahead,
        "_sigma": mean(acc_sig), "_L_prime": mean(acc_lp),
    }
    if profile:
        stats["stage_seconds"] = clock.stages
    return mean(acc), stats
