"""The edge-pixel passes around the camera-ray kernel (camera_kernel.shading_kernel), and the
host launch of the whole: the coarse pass over every pixel, the edge flags (within a pixel's
k x k rays, or against the 4 neighbours' rays at one ray per pixel, neighbour_edges), an
emitter's outline between two pixels that no coarse ray met (neighbour_edges, emitters_only), the
emitter-outline growth (grow_emitter_edges), compaction, and the fine pass over the edge pixels:
ray by ray (rows summed by finish_edges) or multisampled (camera_kernel.msaa_kernel).
"""

from __future__ import annotations

import time

import numpy as np
import warp as wp

from usd_scenes.device import DeviceScene
from .camera import camera_data, tiled_launch_dim
from .camera_kernel import (EDGE_EMITTER, FINE_GRID_MAX, MSAA_CLUSTERS, PASS_COARSE, PASS_FINE, EdgeKey, add_counts,
                            edge_between, msaa_kernel, outline_emission_kernel, shading_kernel)
from .shade_data import LtcScene
from .shadow import VIS_NONE, Counters
from .shadow_data import ShadowData, ShadowScene

__all__ = ["DEFAULT_EDGE_REFINE", "launch_shading", "parse_edge_msaa", "parse_edge_refine", "refined_rays"]


@wp.kernel(enable_backward=False)
def neighbour_edges(keys: wp.array[EdgeKey], width: int, height: int, emitters_only: int, flags: wp.array[wp.int32]):
    """One ray per pixel: a pixel is on an edge where its ray and a 4-neighbour's see different
    surfaces (same_surface), or one of them an emitter and the other not.
    emitters_only (k x k grids, whose coarse pass flagged the pixels its rays straddle): an
    unflagged pixel whose rays all see an emitter next to one whose rays all miss it (or the
    other way round) has the outline between them, inside one of the two or on their border,
    where no coarse ray met it: both are the emitter's outline. (grow_emitter_edges only reaches
    a ring around pixels whose rays straddle it; default.usda's SphereLight at 512 x 512 left
    slivers two pixels from those.) Reads only keys, so flags update in place."""
    p = wp.tid()
    if emitters_only != 0 and flags[p] != 0:
        return
    x = p % width
    y = p // width
    a = keys[p]
    f = int(0)
    for i in range(4):
        nx = x + wp.where(i == 0, 1, wp.where(i == 1, -1, 0))
        ny = y + wp.where(i == 2, 1, wp.where(i == 3, -1, 0))
        if nx >= 0 and nx < width and ny >= 0 and ny < height:
            b = keys[ny * width + nx]
            if emitters_only == 0:
                f = edge_between(f, a, b)
            elif b.emits != a.emits:
                f = EDGE_EMITTER
    if emitters_only == 0 or f != 0:
        flags[p] = f


@wp.kernel(enable_backward=False)
def grow_emitter_edges(flags: wp.array[wp.int32], width: int, height: int, grown: wp.array[wp.int32]):
    """Edge pixels, plus the 8 neighbours of every emitter-outline pixel: an emitter is tens of
    times brighter than what it lights, and a sliver of it that no coarse ray met (so nothing
    flagged that pixel) would be most of the pixel's error."""
    p = wp.tid()
    x = p % width
    y = p // width
    g = wp.where(flags[p] != 0, 1, 0)
    for dy in range(-1, 2):
        for dx in range(-1, 2):
            if x + dx >= 0 and x + dx < width and y + dy >= 0 and y + dy < height:
                if flags[(y + dy) * width + x + dx] == EDGE_EMITTER:
                    g = 1
    grown[p] = g


@wp.kernel(enable_backward=False)
def compact_edges(flags: wp.array[wp.int32], slot: wp.array[wp.int32], edges: wp.array[wp.int32]):
    i = wp.tid()
    if flags[i] != 0:
        edges[slot[i]] = i


@wp.kernel(enable_backward=False)
def finish_edges(edges: wp.array[wp.int32], kr: int, rows: wp.array[wp.vec3], row_counts: wp.array[Counters],
                 with_counts: int, img: wp.array[wp.vec3], counts: wp.array[Counters]):
    """An edge pixel's value: its fine rows summed in order (deterministic), over kr^2."""
    e = wp.tid()
    pix = edges[e]
    acc = wp.vec3(0.0)
    cnt = Counters()
    for r in range(kr):
        acc += rows[e * kr + r]
        if with_counts != 0:
            cnt = add_counts(cnt, row_counts[e * kr + r])
    img[pix] = acc / float(kr * kr)
    if with_counts != 0:
        counts[pix] = add_counts(counts[pix], cnt)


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


def parse_edge_msaa(value) -> int:
    """RenderOptions.extra["edge_msaa"]: False/0 (off), True (MSAA_CLUSTERS surfaces a pixel) or
    1..MSAA_CLUSTERS (fewer: the rest shaded ray by ray; for tests)."""
    n = MSAA_CLUSTERS if value is True else int(value or 0)
    if not 0 <= n <= MSAA_CLUSTERS:
        raise ValueError(f"edge_msaa must be a bool or 0..{MSAA_CLUSTERS}, got {value!r}")
    return n


def fine_grid(k: int, refine: int, neighbours: bool = False) -> int:
    """Side of an edge pixel's fine grid: refine x k, at most FINE_GRID_MAX; k when there is none
    (one ray per pixel has nothing to compare within the pixel: neighbours=True compares it with
    the neighbouring pixels' rays instead)."""
    return max(k, min(k * refine, FINE_GRID_MAX)) if refine > 1 and (k > 1 or neighbours) else k


def refined_rays(width: int, height: int, k: int, refine: int, edge_pixels: int, neighbours: bool = False) -> int:
    """Camera rays a launch traced: the k x k grid everywhere, plus the refined edge pixels'
    (not counted: multisampling's rays to the surfaces' centroids, and the rays that remeasure
    an emitter's outline, camera_kernel.msaa_kernel and outline_emission_kernel)."""
    kr = fine_grid(k, refine, neighbours)
    return width * height * k * k + (edge_pixels * kr * kr if kr > k else 0)


def launch_shading(dscene: DeviceScene, ltc: LtcScene, shd: ShadowScene | None, tabs, camera, width: int, height: int,
                   k: int, aniso: bool, visibility: int, refine: int = 1,
                   neighbours: bool = False, msaa: int = 0) -> tuple[np.ndarray, np.ndarray | None, float, int]:
    """Shade an image: the coarse pass over every pixel, then (refine > 1) the fine pass over
    the edge pixels it flagged, compacted so that every thread of the fine pass has work. With
    k = 1, neighbours=True flags edges by comparing each pixel's ray with its 4 neighbours'.
    msaa = S > 0 shades the edge pixels by multisampling (camera_kernel.msaa_kernel, S <=
    MSAA_CLUSTERS surfaces a pixel shaded once a quadrant each) instead of ray by ray.
    Returns the (H, W, 3) image, the (H, W, 10) counters (None without visibility), the wall
    time in seconds of both passes and the number of edge pixels refined."""
    if neighbours and k > 1:
        raise ValueError(f"--edge-neighbours applies at --spp 1 (one camera ray per pixel); got a {k} x {k} grid")
    dev = dscene.device
    n = width * height
    kr = fine_grid(k, refine, neighbours)
    img = wp.empty(n, dtype=wp.vec3, device=dev)
    counts = wp.zeros(n if visibility != VIS_NONE else 1, dtype=Counters, device=dev)
    data = shd.data if shd is not None else ShadowData()
    ratio = bool(ltc.data.ratio)  # compiled in or out (camera_kernel.camera_funcs)
    kernel = shading_kernel(aniso, visibility, ratio)
    cam = camera_data(camera, width, height)
    none_i, none_v, none_c = (wp.empty(1, dtype=t, device=dev) for t in (wp.int32, wp.vec3, Counters))
    flags = wp.empty(n, dtype=wp.int32, device=dev) if kr > k else none_i  # the coarse pass writes every pixel's
    keys = wp.empty(n if kr > k else 1, dtype=EdgeKey, device=dev)
    fixed = [dscene.data, ltc.data, data, cam, tabs.iso, tabs.aniso, width, height, k, kr]
    t0 = time.perf_counter()
    wp.launch(kernel, dim=tiled_launch_dim(width, height), device=dev,
              inputs=fixed + [PASS_COARSE, none_i, img, counts, flags, none_v, none_c, keys])
    n_edges = 0
    if kr > k:
        wp.launch(neighbour_edges, dim=n, device=dev, inputs=[keys, width, height, int(k > 1), flags])
        grown = wp.empty(n, dtype=wp.int32, device=dev)
        wp.launch(grow_emitter_edges, dim=n, device=dev, inputs=[flags, width, height, grown])
        flags = grown
        slot = wp.empty(n, dtype=wp.int32, device=dev)
        wp.utils.array_scan(flags, slot, inclusive=False)
        n_edges = int(slot[n - 1: n].numpy()[0] + flags[n - 1: n].numpy()[0])
    if n_edges > 0:
        edges = wp.empty(n_edges, dtype=wp.int32, device=dev)
        wp.launch(compact_edges, dim=n, device=dev, inputs=[flags, slot, edges])
        if msaa:
            slots = wp.empty(n_edges * min(int(msaa), MSAA_CLUSTERS), dtype=EdgeKey, device=dev)
            wp.launch(msaa_kernel(aniso, visibility, ratio), dim=n_edges, device=dev, inputs=fixed + [edges, img, counts, slots])
        else:
            rows = wp.empty(n_edges * kr, dtype=wp.vec3, device=dev)
            row_counts = wp.empty(n_edges * kr if visibility != VIS_NONE else 1, dtype=Counters, device=dev)
            wp.launch(kernel, dim=n_edges * kr, device=dev,
                      inputs=fixed + [PASS_FINE, edges, img, counts, flags, rows, row_counts, keys])
            wp.launch(finish_edges, dim=n_edges, device=dev,
                      inputs=[edges, kr, rows, row_counts, int(visibility != VIS_NONE), img, counts])
            wp.launch(outline_emission_kernel(), dim=n_edges, device=dev,
                      inputs=[dscene.data, cam, width, height, kr, edges, img])
    wp.synchronize_device(dev)
    seconds = time.perf_counter() - t0
    c = counts.numpy().reshape(height, width, -1) if visibility != VIS_NONE else None
    return img.numpy().reshape(height, width, 3), c, seconds, n_edges
