"""Online loop of hair-neural (KT et al. 2023): trace to depth beta, let sigma carry the rest.

Per iteration (k = samples_per_iteration samples per pixel, default 1):
  1. trace_fn(beta, None, seed, s0, k): beta-truncated paths, k per pixel -> L', hit features.
  2. pick the training pixels anew (stratified jitter: distinct pixels, even coverage), k times
     as many as for one sample (at most one batch), so training data per sample is unchanged.
  3. trace_fn(beta, pixels, train_seed, s0, slot=...): full paths for those pixels -> E = L - L'
     of the same path (and their own hit features). Steps 2-3 are issued `train_ahead`
     iterations early (TrainAhead; on CUDA on their own streams, beside steps 1, 4 and 5).
  4. one training step on (features, E) of the training records whose primary hit is hair.
  5. sigma = network(features) for every primary hair hit of step 1; pixel += L' + sigma.
k > 1 pays the per-iteration costs (a training step, the launches) once per k samples: on a
GPU they are fixed costs of a few milliseconds, a whole hair-pt sample's worth at 512^2.

Training pixels do not count E twice: every pixel, training or not, gets L' + sigma with L'
from step 1. The full-path samples of step 3 reach the image only through the network, never
directly, so E is counted exactly once (as sigma) and every pixel has the same estimator:
E[pixel] = E[L'] + sigma, whose only bias is the network's error. Using the full L at training
pixels instead would be unbiased there but would mix two estimators, leave a random 1.6 % of
pixels with E's heavy-tailed noise each frame, and tie the image to the training choice. The
price is tracing the training pixels' first beta bounces twice (1.6 % more short paths).
Step 3 uses a different seed so its paths are independent of step 1's.

trace_fn contract (what hair-pt provides; see TraceBatch):
  trace_fn(beta: int, pixels: wp.array[wp.int32] | None, seed: int, sample: int, count: int = 1,
           slot: int = 0) -> TraceBatch
  - pixels None: `count` samples of every pixel, paths cut after depth beta; record j * n + p
    is pixel p = y * width + x (row 0 on top) at sample `sample + j`. Must fill radiance
    (L', depth <= beta), features, hair. residual may be None.
  - pixels given (m distinct indices): full paths for those pixels only at `sample`, m records
    in order, with radiance = L' and residual = E (depth > beta) split from the same path.
  - RNG: rand_init(seed, pixel * spp + sample) as in DESIGN, so (seed, sample) fixes a batch.
  - Arrays live on the trainer's device and stay valid until the next call of the same kind
    (all pixels, or pixels given with the same `slot`): they may be reused buffers, one set
    per slot. Non-hair records may hold anything finite in features.
"""

from __future__ import annotations

import contextlib
import time
from dataclasses import dataclass
from typing import Callable, Protocol

import numpy as np
import torch
import warp as wp

from .trainer import HitFeatures, OnlineTrainer, vec3_view

TRAIN_FRACTION = 0.016
TRAIN_SEED_SALT = 0x2545F491  # keeps step 3's random stream apart from step 1's
TRAIN_AHEAD = 2  # iterations by which the training paths lead their step (TrainAhead)


@dataclass
class TraceBatch:
    radiance: wp.array  # wp.vec3: L' (depth <= beta)
    features: HitFeatures  # primary hit of each record
    hair: wp.array  # wp.int32: 1 where the camera ray's first hit is a fibre
    residual: wp.array | None = None  # wp.vec3: E = L - L' (full paths only)


class TraceFn(Protocol):
    def __call__(self, beta: int, pixels: wp.array | None, seed: int, sample: int, count: int = 1,
                 slot: int = 0) -> TraceBatch: ...


@wp.kernel
def training_pixels_kernel(n: int, seed: int, sample: int, out: wp.array[wp.int32]):
    """Stratified jitter over the pixel index: record i lands in [i n / m, (i + 1) n / m)."""
    i = wp.tid()
    m = out.shape[0]
    rng = wp.rand_init(seed, sample * m + i)
    u = wp.float64(wp.randf(rng))  # float64: i * n overflows int32 and float32 blurs strata
    p = int((wp.float64(i) + u) * (wp.float64(n) / wp.float64(m)))
    out[i] = wp.min(p, n - 1)


class TrainAhead:
    """Step 3's training paths, issued `ahead` iterations before the step that uses them, each
    into its own buffer slot (ahead + 1 slots: pixel list and records). They do not depend on
    the network, so issuing them early changes no record and no pixel, only when the device
    does the work. Why: they are a few thousand long paths, too few threads to fill a GPU and
    latency-bound (about half of a dense-hair iteration when run alone), so on CUDA each slot
    has its own stream and the paths run beside the next iterations' short paths, training
    steps and inference. ahead = 0 overlaps them with step 1 of their own iteration only.
    Without streams (CPU, profiling, streams=False) the launches stay on the current stream,
    in the same order.

    Iteration j (of `its`, iteration_samples' list) picks m_of(samples) of the n pixels
    (training_pixels_kernel, seeded by `seed` and j) and calls trace(pixels, first_sample, slot);
    take(j) hands back (its result, the pixels)."""

    def __init__(self, device, ahead: int, streams: bool, its: list[tuple[int, int]], n: int,
                 m_of: Callable[[int], int], seed: int, trace: Callable[[wp.array, int, int], object]):
        if ahead < 0:
            raise ValueError(f"train_ahead must be >= 0, got {ahead}")
        self.device, self.ahead, self.slots = device, int(ahead), int(ahead) + 1
        self.its, self.n, self.m_of, self.seed, self.trace = its, int(n), m_of, int(seed), trace
        most = max((m_of(c) for _, c in its), default=1)
        self.pixels = [wp.empty(most, dtype=wp.int32, device=device) for _ in range(self.slots)]
        self.streams = [loop_side_stream(device) for _ in range(self.slots)] if streams and device.is_cuda else None
        self.pending: dict[int, tuple[object, wp.array]] = {}
        for j in range(min(self.ahead, len(its))):
            self._issue(j)

    def _launch(self, j: int, slot: int) -> tuple[object, wp.array]:
        s0, c = self.its[j]
        pick = self.pixels[slot][: self.m_of(c)]
        wp.launch(training_pixels_kernel, dim=pick.shape[0], device=self.device, inputs=[self.n, self.seed, j],
                  outputs=[pick])
        return self.trace(pick, s0, slot), pick

    def _issue(self, j: int) -> None:
        slot = j % self.slots
        if self.streams is None:
            self.pending[j] = self._launch(j, slot)
            return
        s = self.streams[slot]
        # Everything queued so far includes step j - slots, the last reader of this slot.
        s.wait_stream(wp.get_stream(self.device))
        with wp.ScopedStream(s):
            self.pending[j] = self._launch(j, slot)

    def start(self, i: int) -> None:
        """At the top of iteration i: issue iteration i + ahead's paths."""
        if i + self.ahead < len(self.its):
            self._issue(i + self.ahead)

    def take(self, i: int) -> tuple[object, wp.array]:
        """Before step i: iteration i's (result, pixels); the current stream waits for its paths."""
        out = self.pending.pop(i)
        if self.streams is not None:
            wp.get_stream(self.device).wait_stream(self.streams[i % self.slots])
        return out


def loop_side_stream(device) -> wp.Stream:
    """A non-blocking CUDA stream (torch's pool streams are): wp.Stream makes blocking ones,
    which the legacy default stream serialises with, so nothing beside it would overlap."""
    return wp.stream_from_torch(torch.cuda.Stream(wp.device_to_torch(device)))


@contextlib.contextmanager
def loop_stream(device):
    """On CUDA, the loop's own non-blocking stream for torch's and Warp's work, in order on it
    with no synchronisation in the loop. Not torch's default stream: that is the legacy NULL
    stream, which waits for every blocking stream and is waited for by them, so the training
    paths' streams (TrainAhead) could not run beside it (measured: their overlap gave 9-13 %
    where the stages' sum predicted about 2x). Entry synchronises the device once, so the
    set-up on other streams (warm-up records, uploads) is done; the loop synchronises at its end."""
    wdev = wp.get_device(device)
    if not wdev.is_cuda:
        yield
        return
    wp.synchronize_device(wdev)
    s = torch.cuda.Stream(wp.device_to_torch(wdev))
    with torch.cuda.stream(s), wp.ScopedStream(wp.stream_from_torch(s)):
        yield


class StageClock:
    """Seconds per loop stage (trace, train_trace, train, infer, accumulate). Only when
    profiling: it synchronises the device at every lap, which the plain loop never does."""

    def __init__(self, device, enabled: bool):
        self.device, self.enabled = device, enabled
        self.stages = {"trace": 0.0, "train_trace": 0.0, "train": 0.0, "infer": 0.0, "accumulate": 0.0}
        self.t = time.perf_counter()

    def lap(self, name: str) -> None:
        if self.enabled:
            wp.synchronize_device(self.device)
            now = time.perf_counter()
            self.stages[name] += now - self.t
            self.t = now


def iteration_samples(spp: int, samples_per_iteration: int) -> list[tuple[int, int]]:
    """(first sample, samples) of each iteration: spp samples, samples_per_iteration at a time."""
    if samples_per_iteration < 1:
        raise ValueError(f"samples_per_iteration must be >= 1, got {samples_per_iteration}")
    k = int(samples_per_iteration)
    return [(s0, min(k, spp - s0)) for s0 in range(0, spp, k)]


def training_count(n_pixels: int, batch: int, fraction: float = TRAIN_FRACTION) -> int:
    """About `fraction` of the pixels, at most one batch, at least one record."""
    return max(1, min(batch, n_pixels, int(round(fraction * n_pixels))))


def render_hair_neural(
    trace_fn: TraceFn, trainer: OnlineTrainer, width: int, height: int, spp: int, beta: int,
    seed: int = 0, train_fraction: float = TRAIN_FRACTION,
    warmup: tuple[HitFeatures, wp.array] | None = None, warmup_steps: int | None = None,
    profile: bool = False, on_iteration: Callable[[int, TraceBatch, wp.array], None] | None = None,
    samples_per_iteration: int = 1, side_stream: bool = True, train_ahead: int = TRAIN_AHEAD,
) -> tuple[np.ndarray, dict]:
    """Render `spp` samples per pixel in ceil(spp / samples_per_iteration) iterations; returns
    the (H, W, 3) mean and stats ("seconds", "losses", "iterations",
    "nonfinite_targets", "train_records", "rejected_samples", "_sigma", "_L_prime", and with
    profile=True "stage_seconds" per stage, which synchronises after each stage). train_ahead:
    iterations by which the training paths lead their step; side_stream=False keeps them on the
    main stream (TrainAhead). Neither changes the image."""
    wdev = wp.device_from_torch(trainer.device)
    # One stream for both (loop_stream): Warp's launches (trace_fn, the pixel picker) and torch's
    # ops, so torch reads what Warp wrote in order, with no synchronisation in the loop.
    with loop_stream(wdev):
        img, stats = _loop(trace_fn, trainer, wdev, width, height, spp, beta, seed, train_fraction,
                           warmup, warmup_steps, profile, on_iteration, samples_per_iteration, side_stream,
                           train_ahead)
    return img, stats


def _loop(trace_fn, trainer, wdev, width, height, spp, beta, seed, train_fraction, warmup, warmup_steps,
          profile, on_iteration, k, side_stream, ahead):
    its = iteration_samples(spp, k)
    k = max((c for _, c in its), default=1)
    dev = trainer.device
    n = width * height
    m_of = lambda c: training_count(n, trainer.batch, train_fraction * c)  # noqa: E731
    sigma = wp.zeros(n * k, dtype=wp.vec3, device=wdev)
    acc = torch.zeros(n, 3, dtype=torch.float64, device=dev)
    acc_lp = torch.zeros_like(acc)
    acc_sig = torch.zeros_like(acc)
    rejected = torch.zeros((), dtype=torch.int64, device=dev)
    clock = StageClock(wdev, profile)
    lap = clock.lap
    train_seed = (seed ^ TRAIN_SEED_SALT) & 0x7FFFFFFF

    t0 = time.perf_counter()
    warm_losses = trainer.warmup(warmup, warmup_steps) if warmup is not None else None
    lap("train")
    # Profiling keeps the stages apart, in order: no side streams then.
    ahead_q = TrainAhead(wdev, ahead, side_stream and not profile, its, n, m_of, train_seed,
                         lambda pick, s0, slot: trace_fn(beta, pick, train_seed, s0, slot=slot))
    lap("train_trace")
    losses = []
    m_total = 0
    for i, (s0, c) in enumerate(its):
        ahead_q.start(i)
        lap("train_trace")
        tb = trace_fn(beta, None, seed, s0, c)
        lap("trace")
        tr, pick = ahead_q.take(i)
        m_total += pick.shape[0]
        if tr.residual is None:
            raise ValueError("trace_fn(beta, pixels, ...) must return residual E for the training pixels")
        losses.append(trainer.step(tr.features, tr.residual, tr.hair))
        lap("train")
        sig_c = sigma[: n * c]
        trainer.infer(tb.features, sig_c, tb.hair)
        lap("infer")
        lp, sg = vec3_view(tb.radiance), vec3_view(sig_c)
        ok = torch.isfinite(lp).all(1, keepdim=True)  # a non-finite L' sample is rejected, as in hair-pt
        rejected += (~ok).sum()
        lp = torch.where(ok, lp, torch.zeros_like(lp)).view(c, n, 3).sum(0)
        sg = sg.view(c, n, 3).sum(0)
        acc_lp += lp
        acc_sig += sg
        acc += lp + sg
        lap("accumulate")
        if on_iteration is not None:
            on_iteration(i, tr, pick)
    wp.synchronize_device(wdev)
    seconds = time.perf_counter() - t0
    shape = (height, width, 3)
    mean = lambda a: (a / spp).reshape(shape).float().cpu().numpy()  # noqa: E731
    stats = {
        "seconds": seconds, "spp": spp, "beta": int(beta), "train_records": m_of(1),
        "iterations": len(losses), "samples_per_iteration": k, "train_records_total": m_total,
        "losses": torch.stack(losses).cpu().tolist() if losses else [],
        "warmup_losses": warm_losses.cpu().tolist() if warm_losses is not None else [],
        "nonfinite_targets": trainer.nonfinite, "rejected_samples": int(rejected.item()),
        "encoding_backend": trainer.backend, "sigma_output": trainer.model.output, "train_ahead": ahead,
        "_sigma": mean(acc_sig), "_L_prime": mean(acc_lp),
    }
    if profile:
        stats["stage_seconds"] = clock.stages
    return mean(acc), stats
