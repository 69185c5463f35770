"""The rendering methods warp_hair provides, registered with usd_scenes.render.

Depth: hair needs deep paths, so `hair-pt` traces max(opts.max_depth, 100) vertices; the CLI
always passes --max-depth (default 8, tuned for the mesh PT), so only a larger value there
raises it. `opts.extra["hair_max_depth"]` sets the depth exactly (any value >= 1, e.g. for
shallow tests). Other `opts.extra` keys: "rr_start" (default 8), "split_aspect" (segment
splitting, default 8; None keeps the tessellation as is), "samples_per_launch" (default pathtrace.SAMPLES_PER_LAUNCH), "tracer" ("megakernel", the default,
"wavefront" or "wavefront-fused": warp_hair.wavefront).

hair-neural and hair-nrc (torch, imported only when they run) take opts.beta and these
`opts.extra` keys: "batch" (training records per step, default 16384), "train_fraction"
(default 0.016), "warmup_records" (paths aimed at points on the curves before the first frame,
default 4 batches; 0 skips the warm-up), "warmup_steps" (default 16), "lr", "backend"
("warp" or "torch" hash grid), "profile" (per-stage times, one sync per stage; default on the
CPU, which runs in order anyway, and off on CUDA, where the syncs stop the overlap),
"train_vertices" (hair-nrc, default 4), "samples_per_iteration" (samples per pixel traced
between two training steps, default 1; see online.py), "train_ahead" (iterations by which the
training paths lead their step, default online.TRAIN_AHEAD), "side_stream" (default True: on CUDA
they run on streams of their own, online.TrainAhead), "sigma_output" ("softplus" or
"linear", warp_hair.mlp; default_sigma_output picks by beta). With beta >= the path depth E is identically 0, so
both run hair-pt itself (same seed, same image) and say so in stats["reduces_to"].
"""

from __future__ import annotations

import importlib.util
import time
from dataclasses import replace

import numpy as np

import warp as wp

from usd_scenes.render import RenderOptions, image_size, register


def hair_depth(opts: RenderOptions) -> int:
    from .pathtrace import HAIR_MIN_DEPTH

    return int(opts.extra.get("hair_max_depth", max(opts.max_depth, HAIR_MIN_DEPTH)))


def _hair(scene, dscene, split_aspect):
    """The curve segments and their BVH, built once per DeviceScene (DeviceScene.cached)."""
    from .hair_device import upload_hair

    def build():
        h = upload_hair(scene, dscene.device, split_aspect)
        wp.synchronize_device(dscene.device)
        return h

    return dscene.cached(("hair", split_aspect), build)


@register("hair-pt", "hair path tracing (Chiang 2016 BSDF, curves + meshes, NEE + MIS, deep paths, L / L' / E)")
def render_hair_pt_method(scene, dscene, opts: RenderOptions):
    from . import pathtrace
    from .hair_device import DEFAULT_SPLIT_ASPECT

    stages, skipped = {}, {}
    t0 = time.perf_counter()
    hair = _hair(scene, dscene, opts.extra.get("split_aspect", DEFAULT_SPLIT_ASPECT))
    stages["curve_bvh"] = time.perf_counter() - t0
    if not scene.curves:
        skipped["curves"] = "no curves in the scene: curve queries are switched off"
    t0 = time.perf_counter()
    tracer = str(opts.extra.get("tracer", "megakernel"))
    if tracer.startswith("wavefront"):
        from . import wavefront

        wp.load_module(wavefront, device=dscene.device)
    else:
        wp.load_module(pathtrace.hair_pt_kernel().module, device=dscene.device)
    stages["compile"] = time.perf_counter() - t0
    w, h = image_size(scene, opts)
    img, stats = pathtrace.render_hair_pt(
        dscene, hair, scene.camera, w, h, spp=opts.spp, seed=opts.seed, max_depth=hair_depth(opts),
        beta=opts.beta, rr_start=int(opts.extra.get("rr_start", pathtrace.RR_START)),
        samples_per_launch=int(opts.extra.get("samples_per_launch", pathtrace.SAMPLES_PER_LAUNCH)), progress=opts.progress,
        tracer=tracer,
    )
    stages["path_trace"] = stats["seconds"]
    stats.update(stages=stages, skipped=skipped, segments=hair.segments, strands=hair.strands)
    return img, stats


NO_TORCH = "" if importlib.util.find_spec("torch") else "not available: it needs torch (pip install torch)"


def default_sigma_output(beta: int) -> str:
    """softplus up to beta 2, where E is most of L and softplus measured best; linear beyond,
    where E is sparse and softplus collapsed (dense hair on the CPU, beta 5 and 13: -3.4 % and
    -2.9 % image bias, against +0.3 % and +0.07 % for linear). Beta 2-4, one seed (RESULTS.md):
    softplus better at 2 (relMSE 1.64e-2 against 1.73e-2), linear at 3 and 4."""
    return "softplus" if beta <= 2 else "linear"


def _learned(scene, dscene, opts: RenderOptions, mode: int):
    """hair-neural (mode 0) and hair-nrc (mode 1): shared setup, warm-up, then their loop."""
    import torch

    from . import neural_trace as nt
    from . import pathtrace
    from .hair_device import DEFAULT_SPLIT_ASPECT
    from .trainer import OnlineTrainer

    depth = hair_depth(opts)
    if opts.beta >= depth:
        img, stats = render_hair_pt_method(scene, dscene, opts)
        stats["reduces_to"] = f"hair-pt (beta {opts.beta} >= depth {depth}: E = 0, no network)"
        return img, stats
    if not scene.curves:
        raise ValueError(f"{scene.source}: hair-neural / hair-nrc need curves; the scene has none (use pt)")
    ex = opts.extra
    stages = {}
    t0 = time.perf_counter()
    hair = _hair(scene, dscene, ex.get("split_aspect", DEFAULT_SPLIT_ASPECT))
    stages["curve_bvh"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    wp.load_module(nt, device=dscene.device)
    stages["compile"] = time.perf_counter() - t0
    w, h = image_size(scene, opts)
    tracer = nt.HairTracer(dscene, hair, scene.camera, w, h, opts.spp, depth,
                           int(ex.get("rr_start", pathtrace.RR_START)), mode)
    kw = {k: ex[k] for k in ("lr", "backend") if k in ex}
    kw["output"] = str(ex.get("sigma_output") or default_sigma_output(opts.beta))
    trainer = OnlineTrainer(nt.curve_bounds(hair, scene if mode == 1 else None), dscene.device, seed=opts.seed,
                            batch=int(ex.get("batch", 16384)), **kw)
    t0 = time.perf_counter()
    n_warm = int(ex.get("warmup_records", 4 * trainer.batch))
    warm_losses = []
    if n_warm > 0:
        rec = nt.warmup_records(tracer, n_warm, opts.beta if mode == 0 else 0, opts.seed)
        feats, targets = nt.compact(rec)
        if len(feats):
            warm_losses = trainer.warmup((feats, targets), int(ex.get("warmup_steps", 16))).cpu().tolist()
    wp.synchronize_device(dscene.device)
    stages["warmup"] = time.perf_counter() - t0
    frac = float(ex.get("train_fraction", 0.016))
    prof = bool(ex.get("profile", not wp.get_device(dscene.device).is_cuda))
    spi = int(ex.get("samples_per_iteration", 1))
    side = bool(ex.get("side_stream", True))
    from .online import TRAIN_AHEAD

    ahead = int(ex.get("train_ahead", TRAIN_AHEAD))
    if mode == 0:
        from .online import render_hair_neural

        img, st = render_hair_neural(tracer, trainer, w, h, opts.spp, opts.beta, seed=opts.seed,
                                     train_fraction=frac, profile=prof, samples_per_iteration=spi, side_stream=side, train_ahead=ahead)
    else:
        from .nrc import TRAIN_VERTICES, render_hair_nrc

        img, st = render_hair_nrc(tracer, trainer, opts.spp, opts.beta, seed=opts.seed, train_fraction=frac,
                                  train_vertices=int(ex.get("train_vertices", TRAIN_VERTICES)), profile=prof,
                                  samples_per_iteration=spi, side_stream=side, train_ahead=ahead)
    st["warmup_losses"] = warm_losses
    st["warmup_records"] = n_warm
    stages["frames"] = st["seconds"]
    if "stage_seconds" in st:
        s = st["stage_seconds"]
        total = max(sum(s.values()), 1e-12)
        stages.update(path_trace=s["trace"] + s["train_trace"], training=s["train"], inference=s["infer"])
        st["stage_shares"] = {"path_tracing": (s["trace"] + s["train_trace"]) / total, "training": s["train"] / total,
                              "inference": s["infer"] / total, "accumulate": s["accumulate"] / total}
    st.update(stages=stages, skipped={}, segments=hair.segments, strands=hair.strands, max_depth=depth,
              paths_traced=tracer.rays_launched, torch_threads=torch.get_num_threads())
    return img, st


# auto on curves: hair-neural skips the rays beyond depth beta for all but the training pixels,
# so it pays only where those are most of the work. Measured (RESULTS.md, "Neural hair"; shares
# from benchmarks.hair_auto_probe): with 75-77 % of the rays beyond beta (dense blond hair, beta 1)
# it is 3-6.6x faster than hair-pt at equal error; with 46-49 % (the same, beta 5) 0.6-1.6x; with
# < 6 % (the bundled sparse scenes) 0.24-0.34x.
AUTO_NEURAL_SHARE = 0.6
AUTO_PROBE_PIXELS = 64  # the probe image's longer side (1 spp)


def rays_beyond(hist, beta: int) -> float:
    """Share of a hair-pt frame's rays cast beyond depth beta, from its path-length histogram
    (a path of n scattering vertices casts n + 1 rays, of which max(n - beta, 0) are beyond)."""
    hist, n = np.asarray(hist), np.arange(len(hist))
    return float((hist * np.maximum(n - beta, 0)).sum() / max((hist * (n + 1)).sum(), 1))


def probe_options(scene, opts: RenderOptions) -> RenderOptions:
    """auto_hair's probe: opts at 1 spp, AUTO_PROBE_PIXELS on the image's longer side."""
    w, h = image_size(scene, opts)
    s = AUTO_PROBE_PIXELS / max(w, h)
    return replace(opts, spp=1, resolution=(max(int(w * s), 1), max(int(h * s), 1)), progress=False)


def auto_hair(scene, dscene, opts: RenderOptions):
    """`--method auto` on a scene with curves: a 1-spp hair-pt probe at a small size measures the
    share of rays beyond beta, and hair-neural runs only where that share is AUTO_NEURAL_SHARE or
    more (and torch is there); otherwise hair-pt. stats["auto"] says what was measured. The
    probe builds the fibre tree and compiles, so those stages carry its times."""
    probe = probe_options(scene, opts)
    _, pst = render_hair_pt_method(scene, dscene, probe)
    share = rays_beyond(pst["path_length_histogram"], opts.beta)
    neural = share >= AUTO_NEURAL_SHARE and not NO_TORCH and opts.beta < hair_depth(opts)
    why = (f"{share:.0%} of the probe's rays are beyond beta {opts.beta}: "
           + (f"hair-neural (>= {AUTO_NEURAL_SHARE:.0%})" if neural else f"hair-pt (hair-neural pays from {AUTO_NEURAL_SHARE:.0%})"))
    img, stats = (render_hair_neural_method if neural else render_hair_pt_method)(scene, dscene, opts)
    stages = stats.setdefault("stages", {})
    for k in ("curve_bvh", "compile"):
        stages[k] = stages.get(k, 0.0) + pst["stages"][k]
    stages["auto_probe"] = pst["stages"]["path_trace"]
    stats["method"] = "hair-neural" if neural else "hair-pt"
    stats["auto"] = {"rays_beyond_beta": share, "threshold": AUTO_NEURAL_SHARE, "probe_seconds": stages["auto_probe"],
                     "probe_resolution": list(probe.resolution), "chose": stats["method"], "why": why}
    return img, stats


@register("hair-neural", "hair path tracing to depth beta plus an online-trained MLP for E at the primary hit "
          "(KT et al. 2023)", missing=NO_TORCH)
def render_hair_neural_method(scene, dscene, opts: RenderOptions):
    return _learned(scene, dscene, opts, 0)


@register("hair-nrc", "baseline: neural radiance cache queried where a beta-truncated hair path ends",
          missing=NO_TORCH)
def render_hair_nrc_method(scene, dscene, opts: RenderOptions):
    return _learned(scene, dscene, opts, 1)
