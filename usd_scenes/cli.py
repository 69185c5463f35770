"""`warp-render`: parse arguments, call usd_scenes.render, write EXR + PNG, report."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="warp-render",
        description="Render a USD scene with warp-pbr. With no SCENE, renders the bundled default scene.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    p.add_argument("scene", nargs="?", default=None, help="USD stage (.usda/.usdc/.usdz); default: the bundled default.usda")
    p.add_argument("-o", "--output", default="render.exr", help="output EXR path (a PNG preview is written next to it)")
    p.add_argument("--method", default="auto", help="auto, pt, ltc, ltc-shadow, hair-pt, hair-neural or hair-nrc; auto picks the fastest method that computes what was asked for (analytic methods only with --max-depth 1; on curves a short probe picks hair-neural or hair-pt)")
    p.add_argument("--spp", type=int, default=None, help="samples per pixel; for ltc and ltc-shadow, camera rays per pixel on a k x k grid (antialiasing). Default: 64 for the path tracers; for ltc and ltc-shadow one ray per pixel with edge pixels found against the neighbours and multisampled at 16 x 16, their fastest setting at equal error (--spp 1 --edge-neighbours --edge-refine 16 --edge-msaa)")
    p.add_argument("--resolution", type=int, nargs=2, metavar=("W", "H"), default=None, help="image size; overrides the stage's UsdRender.Settings (default 640 360 when neither is given)")
    p.add_argument("--device", default=None, help="cpu or cuda:N (default: cuda:0 when available, else cpu)")
    p.add_argument("--seed", type=int, default=0, help="random seed; the same seed gives the same image on the same device")
    p.add_argument("--max-depth", type=int, default=8, help="path depth; 1 = direct lighting only")
    p.add_argument("--beta", type=int, default=5, help="hair-neural: path depth traced before the network takes over")
    p.add_argument("--samples-per-iteration", type=int, default=1, help="hair-neural, hair-nrc: samples per pixel traced between two training steps")
    p.add_argument("--sigma-output", choices=("softplus", "linear"), default=None, help="hair-neural, hair-nrc: the network's last activation. Default: softplus up to beta 2, linear (clamped at 0 when inferring) beyond, where E is sparse and softplus can die (warp_hair/mlp.py)")
    p.add_argument("--profile", action="store_true", help="hair-neural, hair-nrc: per-stage times (path tracing, training, inference) with one sync per stage; always on on the CPU, off by default on CUDA, where the syncs stop the training paths from running beside the rest")
    p.add_argument("--tracer", choices=("megakernel", "wavefront", "wavefront-fused", "wavefront-sorted"), default="megakernel", help="hair-pt: one kernel per path vertex, or one kernel per stage over queues of live paths and of shadow rays (wavefront-fused: shadow rays traced with the bookkeeping; wavefront-sorted: each wave's rays reordered by direction and origin); the same image")
    p.add_argument("--visibility", default="analytic", help="ltc-shadow: 'analytic' (exact visible polygons) or 'rays:N' (LTC x the shadow ratio from N rays)")
    p.add_argument("--max-loop-edges", type=int, default=0, help="ltc-shadow: occluder silhouettes longer than this take the shadow-ray fallback (0: none; exact at any length)")
    p.add_argument("--edge-refine", type=int, default=None, help="ltc, ltc-shadow: pixels whose camera rays straddle a geometric edge are shaded again with (N k)^2 rays (1: off; default 4 with --spp given, 16 with the default sampling)")
    p.add_argument("--edge-neighbours", action="store_true", help="ltc, ltc-shadow at --spp 1: find edges by comparing each pixel's ray with its 4 neighbours' and shade those pixels with N^2 rays")
    p.add_argument("--edge-msaa", action="store_true", help="ltc, ltc-shadow: shade each surface an edge pixel's fine rays see once, at their centroid, weighted by its coverage (multisampling: faster, smooth shading assumed within a pixel)")
    p.add_argument("--no-ltc-ratio", action="store_true", help="ltc, ltc-shadow: the plain LTC specular integral, without the ratio correction against the exact GGX lobe and Fresnel (warp_ltc.ltc_ratio; faster, the tables' error)")
    p.add_argument("--exposure", type=float, default=0.0, help="PNG preview exposure in stops (the EXR is never scaled)")
    p.add_argument("--no-preview", action="store_true", help="do not write the PNG preview")
    p.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    p.add_argument("--json", action="store_true", help="print a machine-readable summary (method, times, stages run and skipped)")
    return p


CLI_PATH_SPP = 64  # --spp of the path tracers when it is not given (render.default_sampling)


def _fail(msg: str) -> int:
    print(f"warp-render: error: {msg}", file=sys.stderr)
    return 2


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    import warp as wp

    wp.config.log_level = wp.LOG_WARNING  # keep stdout clean for --json; Warp's banner is not an error
    from . import default_scene_path, load
    from .errors import SceneError
    from .film import write_exr, write_png
    from .render import MethodUnavailable, RenderOptions, render_with_stats

    if (args.spp is not None and args.spp < 1) or args.max_depth < 1:
        return _fail(f"--spp and --max-depth must be >= 1 (got {args.spp}, {args.max_depth})")
    if args.samples_per_iteration < 1:
        return _fail(f"--samples-per-iteration must be >= 1 (got {args.samples_per_iteration})")
    path = args.scene or default_scene_path()
    opts = RenderOptions(
        spp=args.spp, seed=args.seed, max_depth=args.max_depth, device=args.device,
        resolution=tuple(args.resolution) if args.resolution else None, beta=args.beta,
        progress=not (args.no_progress or args.json), extra={"visibility": args.visibility, "max_loop_edges": args.max_loop_edges, "edge_refine": args.edge_refine,
               "edge_neighbours": args.edge_neighbours, "edge_msaa": args.edge_msaa, "ltc_ratio": not args.no_ltc_ratio,
               "samples_per_iteration": args.samples_per_iteration, "tracer": args.tracer,
               "sigma_output": args.sigma_output, **({"profile": True} if args.profile else {})},
    )
    try:
        scene = load(path)
        img, stats = render_with_stats(scene, args.method, opts, path_spp=CLI_PATH_SPP)
        out = Path(args.output)
        write_exr(out, img)
        if not args.no_preview:
            write_png(out.with_suffix(".png"), img, args.exposure)
    except (SceneError, MethodUnavailable, ValueError, OSError, RuntimeError) as e:
        return _fail(str(e))
    stats = {k: v for k, v in stats.items() if not k.startswith("_")}
    stats["output"] = str(out)
    if args.json:
        print(json.dumps(stats, indent=2, default=float))
    else:
        print(f"{stats['method']} on {stats['device']}: {img.shape[1]}x{img.shape[0]} in {stats['seconds_total']:.2f} s -> {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
