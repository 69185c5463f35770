"""The rendering methods warp_ltc provides, registered with usd_scenes.render."""

from __future__ import annotations

import time

import warp as wp

from usd_scenes.render import RenderOptions, image_size, register


@register("pt", "reference path tracing (light + BSDF sampling, MIS, Russian roulette)")
def render_pt_method(scene, dscene, opts: RenderOptions):
    from . import reference

    t0 = time.perf_counter()
    wp.load_module(reference.pt_kernel().module, device=dscene.device)
    compile_s = time.perf_counter() - t0
    w, h = image_size(scene, opts)
    img, stats = reference.render_pt(
        dscene, scene.camera, w, h, spp=opts.spp, seed=opts.seed, max_depth=opts.max_depth,
        mis_mode=opts.extra.get("mis_mode", reference.MIS_BOTH), progress=opts.progress,
    )
    stats["stages"] = {"compile": compile_s, "path_trace": stats["seconds"]}
    skipped = {}
    if not scene.curves:
        skipped["hair"] = "no curves in the scene"
    stats["skipped"] = skipped
    return img, stats


@register("ltc", "analytic LTC direct lighting, unshadowed (rect, disk, sphere, cylinder and mesh lights)")
def render_ltc_method(scene, dscene, opts: RenderOptions):
    from . import shade

    return shade.render_scene(scene, dscene, opts)


@register("ltc-shadow", "analytic LTC direct lighting with analytic soft shadows (KT et al. 2021); "
          "--visibility rays:N for the ratio estimator with N shadow rays")
def render_ltc_shadow_method(scene, dscene, opts: RenderOptions):
    from . import shadow

    return shadow.render_scene(scene, dscene, opts)
