"""Host side of the camera-ray passes (warp_ltc/camera_kernel.py): the coarse pass, the fine
pass over the edge pixels it flagged, and after each the pairs it deferred (pair_kernel),
in chunks whose defer flags fit DEFER_MAX."""

from __future__ import annotations

import time

import numpy as np
import warp as wp

from usd_scenes.device import DeviceScene
from .camera import camera_data, tile_pixel, tiled_launch_dim
from .camera_kernel import (
    FINE_GRID_MAX, PASS_COARSE, PASS_FINE, add_counts, compact_edges, finish_edges, grow_emitter_edges, pair_kernel,
    shading_kernel,
)
from .shade_data import LtcScene
from .shadow import VIS_NONE, Counters
from .shadow_data import ShadowData, ShadowScene

DEFAULT_EDGE_REFINE = 4


def parse_edge_refine(value) -> int:
    """RenderOptions.extra["edge_refine"]: 1 (off) or more; default DEFAULT_EDGE_REFINE."""
    try:
        n = int(DEFAULT_EDGE_REFINE if value is None else value)
    except (TypeError, ValueError):
        n = 0
    if n < 1:
        raise ValueError(f"--edge-refine must be an integer >= 1 (1: off), got {value!r}")
    return n


def fine_grid(k: int, refine: int) -> int:
    """Side of an edge pixel's fine grid: refine x k, at most FINE_GRID_MAX; k when there is none."""
    return max(k, min(k * refine, FINE_GRID_MAX)) if refine > 1 and k > 1 else k


def refined_rays(width: int, height: int, k: int, refine: int, edge_pixels: int) -> int:
    """Camera rays a launch traced: the k x k grid everywhere, plus the refined edge pixels'."""
    kr = fine_grid(k, refine)
    return width * height * k * k + (edge_pixels * kr * kr if kr > k else 0)


DEFER_MAX = 1 << 26  # defer flags per chunk of targets (256 MB with their scan): bounds the memory


@wp.kernel(enable_backward=False)
def add_deferred(entries: wp.array[wp.int32], per_target: int, vals: wp.array[wp.vec3], cnts: wp.array[Counters],
                 mode: int, t0: int, width: int, height: int, scale: float, out: wp.array[wp.vec3],
                 out_counts: wp.array[Counters], with_counts: int):
    """The first entry of each target's run (entries are sorted) adds the run's values in order
    (deterministic), times scale, and its counters, to the target's pixel or row."""
    e = wp.tid()
    t = entries[e] // per_target
    if e > 0 and entries[e - 1] // per_target == t:
        return
    acc = wp.vec3(0.0)
    cnt = Counters()
    i = e
    while i < entries.shape[0] and entries[i] // per_target == t:
        acc += vals[i]
        cnt = add_counts(cnt, cnts[i])
        i += 1
    dst = wp.where(mode == PASS_COARSE, tile_pixel(t0 + t, width, height), t0 + t)
    out[dst] = out[dst] + acc * scale
    if with_counts != 0:
        out_counts[dst] = add_counts(out_counts[dst], cnt)


def _shade_targets(kernel, pairs, fixed: list, mode: int, targets: int, rays: int, lights: int, outputs: list,
                   scale: float, dev) -> int:
    """Launch the camera kernel over `targets` (pixels in tile order or fine rows) in chunks
    whose defer flags fit DEFER_MAX, and after each chunk the deferred pairs it flagged (pairs:
    None without visibility). Returns the number of deferred pairs."""
    img, counts, _, rows, row_counts = outputs[:5]
    out, out_counts = (img, counts) if mode == PASS_COARSE else (rows, row_counts)
    per_target = rays * max(lights, 1)
    chunk = targets if pairs is None else max(1, min(targets, DEFER_MAX // per_target))
    none_i = wp.empty(1, dtype=wp.int32, device=dev)
    deferred = 0
    for t0 in range(0, targets, chunk):
        m = min(chunk, targets - t0)
        defer = wp.zeros(m * per_target, dtype=wp.int32, device=dev) if pairs is not None else none_i
        wp.launch(kernel, dim=m, device=dev, inputs=fixed + [mode, *outputs[5:], t0, *outputs[:5], defer])
        if pairs is None:
            continue
        slot = wp.empty_like(defer)
        wp.utils.array_scan(defer, slot, inclusive=False)
        n = int(slot[-1:].numpy()[0] + defer[-1:].numpy()[0])
        if n == 0:
            continue
        entries = wp.empty(n, dtype=wp.int32, device=dev)
        wp.launch(compact_edges, dim=defer.shape[0], device=dev, inputs=[defer, slot, entries])
        vals = wp.empty(n, dtype=wp.vec3, device=dev)
        cnts = wp.empty(n, dtype=Counters, device=dev)
        wp.launch(pairs, dim=n, device=dev, inputs=fixed + [mode, *outputs[5:], t0, rays, entries, vals, cnts])
        wp.launch(add_deferred, dim=n, device=dev, inputs=[entries, per_target, vals, cnts, mode, t0, fixed[6], fixed[7],
                                                           scale, out, out_counts, 1])
        deferred += n
    return deferred


def launch_shading(dscene: DeviceScene, ltc: LtcScene, shd: ShadowScene | None, tabs, camera, width: int, height: int,
                   k: int, aniso: bool, visibility: int, refine: int = 1) -> tuple[np.ndarray, np.ndarray | None, float, int, int]:
    """Shade an image: the coarse pass over every pixel, then (refine > 1) the fine pass over
    the edge pixels it flagged, compacted so that every thread of the fine pass has work; with
    visibility, each pass is followed by the pairs it deferred (pair_kernel).
    Returns the (H, W, 3) image, the (H, W, 10) counters (None without visibility), the wall
    time in seconds of both passes, the number of edge pixels refined and of deferred pairs."""
    dev = dscene.device
    n = width * height
    kr = fine_grid(k, refine)
    vis = visibility != VIS_NONE
    img = wp.empty(n, dtype=wp.vec3, device=dev)
    counts = wp.zeros(n if vis else 1, dtype=Counters, device=dev)
    data = shd.data if shd is not None else ShadowData()
    kernel = shading_kernel(aniso, visibility)
    pairs = pair_kernel(aniso) if vis else None
    cam = camera_data(camera, width, height)
    none_i, none_v, none_c = (wp.empty(1, dtype=t, device=dev) for t in (wp.int32, wp.vec3, Counters))
    flags = wp.empty(n, dtype=wp.int32, device=dev) if kr > k else none_i  # the coarse pass writes every pixel's
    fixed = [dscene.data, ltc.data, data, cam, tabs.iso, tabs.aniso, width, height, k, kr]
    lights = dscene.data.num_lights
    t0 = time.perf_counter()
    deferred = _shade_targets(kernel, pairs, fixed, PASS_COARSE, tiled_launch_dim(width, height), k * k, lights,
                              [img, counts, flags, none_v, none_c, none_i], 1.0 / (k * k), dev)
    n_edges = 0
    if kr > k:
        grown = wp.empty(n, dtype=wp.int32, device=dev)
        wp.launch(grow_emitter_edges, dim=n, device=dev, inputs=[flags, width, height, grown])
        flags = grown
        slot = wp.empty(n, dtype=wp.int32, device=dev)
        wp.utils.array_scan(flags, slot, inclusive=False)
        n_edges = int(slot[n - 1: n].numpy()[0] + flags[n - 1: n].numpy()[0])
        if n_edges > 0:
            edges = wp.empty(n_edges, dtype=wp.int32, device=dev)
            wp.launch(compact_edges, dim=n, device=dev, inputs=[flags, slot, edges])
            rows = wp.empty(n_edges * kr, dtype=wp.vec3, device=dev)
            row_counts = wp.zeros(n_edges * kr if vis else 1, dtype=Counters, device=dev)
            deferred += _shade_targets(kernel, pairs, fixed, PASS_FINE, n_edges * kr, kr, lights,
                                       [img, counts, flags, rows, row_counts, edges], 1.0, dev)
            wp.launch(finish_edges, dim=n_edges, device=dev,
                      inputs=[edges, kr, rows, row_counts, int(vis), img, counts])
    wp.synchronize_device(dev)
    seconds = time.perf_counter() - t0
    c = counts.numpy().reshape(height, width, -1) if vis else None
    return img.numpy().reshape(height, width, 3), c, seconds, n_edges, deferred
