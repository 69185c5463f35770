"""`render()`: one entry point over all methods. A method is one registered function.

A method receives the host Scene, its DeviceScene and the RenderOptions, and returns the
(H, W, 3) image plus a stats dict. `stages` (name -> seconds) and `skipped` (name -> reason)
in that dict are what `--json` and the benchmarks report.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from typing import Callable

import numpy as np

from .scene import Scene

DEFAULT_RESOLUTION = (640, 360)


@dataclass
class RenderOptions:
    spp: int | None = None  # None: the method's default (default_sampling)
    seed: int = 0
    max_depth: int = 8
    device: str | None = None
    resolution: tuple[int, int] | None = None  # overrides UsdRender.Settings when given
    beta: int = 5
    progress: bool = False
    extra: dict = field(default_factory=dict)


@dataclass
class Method:
    name: str
    fn: Callable | None
    summary: str
    missing: str = ""  # why it is not available yet
    curves: bool = False  # renders BasisCurves (hair)


class MethodUnavailable(ValueError):
    pass


METHODS: dict[str, Method] = {}


def register(name: str, summary: str, missing: str = "", curves: bool | None = None):
    """Decorator: `@register("pt", "reference path tracing")` over fn(scene, dscene, opts);
    curves: whether it renders curve prims (default: the hair-* methods do)."""

    def wrap(fn):
        METHODS[name] = Method(name, None if missing else fn, summary, missing,
                               name.startswith("hair") if curves is None else curves)
        return fn

    return wrap


def _load_methods():
    from warp_ltc import methods as _ltc_methods  # noqa: F401  (registers pt, ltc...)
    from warp_hair import methods as _hair_methods  # noqa: F401  (registers hair-pt...)


PATH_SPP = 16  # spp of the path tracers when none is given (the CLI asks for 64)
# ltc, ltc-shadow when no spp is given: one camera ray, edges found against the neighbours'
# rays and multisampled 16 x 16, their fastest setting at equal error (CPU, 256 x 144: 18x lower
# MSE than the PT at equal time on default.usda, where a 4 x 4 grid gives 1.7x;
# benchmarks/RESULTS.md, "Analytic soft shadows").
ANALYTIC_SAMPLING = {"edge_neighbours": True, "edge_refine": 16, "edge_msaa": True}


def default_sampling(method: str, opts: RenderOptions, path_spp: int = PATH_SPP) -> RenderOptions:
    """opts with spp filled in for `method` where it is None (a copy; extra flags already set
    win over ANALYTIC_SAMPLING's)."""
    if opts.spp is not None:
        return opts
    if method in ("ltc", "ltc-shadow"):
        fast = {k: v for k, v in ANALYTIC_SAMPLING.items() if not opts.extra.get(k)}
        return replace(opts, spp=1, extra={**opts.extra, **fast})
    return replace(opts, spp=path_spp)


def resolve_method(name: str, scene: Scene, opts: RenderOptions | None = None) -> Method:
    """The method to run. `auto` takes the fastest one that computes what was asked for:
    the analytic (direct-lighting) methods only when --max-depth is 1 and no DomeLight needs
    lighting, and among those only shadowed ones, since unshadowed LTC is exact only where
    nothing occludes a light. On a scene with curves a short hair-pt probe decides between
    hair-neural and hair-pt (warp_hair.methods.auto_hair)."""
    _load_methods()
    opts = opts or RenderOptions()
    if name == "auto":
        from .scene import LightKind

        # The analytic methods light with area lights only: a dome needs the path tracer.
        analytic = opts.max_depth == 1 and not any(li.kind == LightKind.DOME for li in scene.lights)
        if scene.curves:  # hair-neural or hair-pt, decided by a probe of the scene's paths
            from warp_hair.methods import auto_hair

            return Method("auto", auto_hair, "hair-neural where most rays are beyond beta, else hair-pt", curves=True)
        for p in (["ltc-shadow"] if analytic else []) + ["pt"]:
            if METHODS[p].fn is not None:
                return METHODS[p]
    if name not in METHODS:
        raise MethodUnavailable(f"unknown method {name!r}; choose from auto, {', '.join(sorted(METHODS))}")
    m = METHODS[name]
    if m.fn is None:
        raise MethodUnavailable(f"method {name!r} ({m.summary}) is {m.missing}")
    return m


def render_with_stats(scene: Scene | str, method: str = "auto", opts: RenderOptions | None = None, dscene=None,
                      path_spp: int = PATH_SPP):
    """Render and return (image, stats). `scene` may be a path to a USD stage. `dscene`: the
    DeviceScene of an earlier upload(scene, device) to reuse (its BVHs, the hair BVH included,
    are built once), for benchmarks that render one scene many times. `path_spp`: the path
    tracers' spp where opts.spp is None (default_sampling)."""
    import warp as wp

    from .device import upload

    opts = opts or RenderOptions()
    stages: dict[str, float] = {}
    t0 = time.perf_counter()
    if isinstance(scene, str):
        from . import load  # the public function (usd_scenes/__init__.py)

        scene = load(scene)
        stages["load"] = time.perf_counter() - t0
    m = resolve_method(method, scene, opts)
    opts = default_sampling(m.name, opts, path_spp)
    _warn_unrendered(scene, m)
    t1 = time.perf_counter()
    if dscene is None:
        dscene = upload(scene, opts.device)
        wp.synchronize_device(dscene.device)
    elif opts.device is not None and str(wp.get_device(opts.device)) != dscene.device:
        raise ValueError(f"render_with_stats: dscene lives on {dscene.device}, opts.device is {opts.device}")
    stages["upload"] = time.perf_counter() - t1
    img, stats = m.fn(scene, dscene, opts)
    stats["stages"] = {**stages, **stats.get("stages", {})}
    stats.setdefault("skipped", {})
    stats.setdefault("method", m.name)  # auto on curves names the method it ran
    stats.setdefault("spp", opts.spp)  # as default_sampling filled it in
    stats.update(device=dscene.device, scene=scene.source, **dscene.stats)
    stats["seconds_total"] = time.perf_counter() - t0
    return img, stats


def _warn_unrendered(scene: Scene, method: Method) -> None:
    """Never a silent black image: say when the scene or method leaves the image dark."""
    import warnings

    if not scene.lights:
        warnings.warn(f"{scene.source}: the scene has no lights, so the image will be black", stacklevel=3)
    if scene.curves and not method.curves:
        warnings.warn(f"{scene.source}: method {method.name!r} does not render the {len(scene.curves)} curve prim(s); use hair-pt", stacklevel=3)


def render(scene: Scene | str, method: str = "auto", spp: int | None = None, device: str | None = None,
           **kwargs) -> np.ndarray:
    """(H, W, 3) float32 linear RGB; kwargs are RenderOptions fields. spp None: the method's
    default (default_sampling)."""
    img, _ = render_with_stats(scene, method, RenderOptions(spp=spp, device=device, **kwargs))
    return img


def image_size(scene: Scene, opts: RenderOptions) -> tuple[int, int]:
    w, h = opts.resolution or scene.resolution or DEFAULT_RESOLUTION
    if w <= 0 or h <= 0:
        raise ValueError(f"{scene.source}: resolution must be positive, got {w}x{h}")
    return int(w), int(h)
