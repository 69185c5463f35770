"""The rendering methods warp_hair provides, registered with usd_scenes.render.

Depth: hair needs deep paths, so `hair-pt` traces max(opts.max_depth, 100) vertices; the CLI
always passes --max-depth (default 8, tuned for the mesh PT), so only a larger value there
raises it. `opts.extra["hair_max_depth"]` sets the depth exactly (any value >= 1, e.g. for
shallow tests). Other `opts.extra` keys: "rr_start" (default 8), "split_aspect" (segment
splitting, default 8; None keeps the tessellation as is), "samples_per_launch" (default 1).
"""

from __future__ import annotations

import time

import warp as wp

from usd_scenes.render import RenderOptions, image_size, register


def hair_depth(opts: RenderOptions) -> int:
    from .pathtrace import HAIR_MIN_DEPTH

    return int(opts.extra.get("hair_max_depth", max(opts.max_depth, HAIR_MIN_DEPTH)))


@register("hair-pt", "hair path tracing (Chiang 2016 BSDF, curves + meshes, NEE + MIS, deep paths, L / L' / E)")
def render_hair_pt_method(scene, dscene, opts: RenderOptions):
    from . import pathtrace
    from .hair_device import DEFAULT_SPLIT_ASPECT, upload_hair

    stages, skipped = {}, {}
    t0 = time.perf_counter()
    hair = upload_hair(scene, dscene.device, opts.extra.get("split_aspect", DEFAULT_SPLIT_ASPECT))
    wp.synchronize_device(dscene.device)
    stages["curve_bvh"] = time.perf_counter() - t0
    if not scene.curves:
        skipped["curves"] = "no curves in the scene: curve queries are switched off"
    t0 = time.perf_counter()
    wp.load_module(pathtrace, device=dscene.device)
    stages["compile"] = time.perf_counter() - t0
    w, h = image_size(scene, opts)
    img, stats = pathtrace.render_hair_pt(
        dscene, hair, scene.camera, w, h, spp=opts.spp, seed=opts.seed, max_depth=hair_depth(opts),
        beta=opts.beta, rr_start=int(opts.extra.get("rr_start", pathtrace.RR_START)),
        samples_per_launch=int(opts.extra.get("samples_per_launch", 1)), progress=opts.progress,
    )
    stages["path_trace"] = stats["seconds"]
    stats.update(stages=stages, skipped=skipped, segments=hair.segments, strands=hair.strands)
    return img, stats
