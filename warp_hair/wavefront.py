"""Wavefront hair path tracing: `path_step`'s stages as kernels of their own.

The megakernel (warp_hair.pathtrace) runs a whole vertex per loop iteration, so the lanes of a
warp sit in different stages (traversal loops of different lengths, fibre or mesh shading,
shadow rays) and the inlined kernel outgrows the instruction cache. Here each wave runs, over
the queue of live paths: closest-hit traversal (`wf_intersect`); scattering (`wf_scatter`:
emission, the next-event sample, the BSDF sample), which queues the shadow rays it casts; their
any-hit traversal (`wf_shadow`); and the per-pixel bookkeeping (`wf_resolve`), which starts a
finished path's next sample and compacts the queue for the next wave. Without the shadow
queue ("wavefront-fused"), wf_resolve traces each path's shadow ray itself. "wavefront-sorted"
orders each wave's queue by its rays (direction octant, then the Morton code of the origin in
the fibres' bounds) before the closest-hit kernel, so that a warp's rays visit the same tree
nodes (ray reordering, as in Garanzha and Loop 2010 / Meister et al. 2020).

Each path slot owns one pixel and runs its samples in order, with the megakernel's seeds, so
every tracer gives the same images, E and ray counts (tests/test_hair_pt.py::test06c); they
differ only in speed.
"""

from __future__ import annotations

import time

import numpy as np
import warp as wp

from usd_scenes.device import SceneData
from warp_ltc.camera import CameraData, tile_pixel, tiled_launch_dim
from .hair_device import HairData
from .path_vertex import (
    PathHit, PathParams, PathState, ShadowRay, add_at_depth, path_intersect, path_scatter, shadow_blocked, shadow_resolve,
)
from .pathtrace import HairFilm, camera_sample, film_add
from .ploc_bvh import spread_bits

import os  # noqa: E402

# WARP_PBR_WAVEFRONT_FAST_MATH=1: the stage kernels with CUDA's fast_math, as the megakernel (A/B switch)
wp.set_module_options({"enable_backward": False, "fast_math": os.environ.get("WARP_PBR_WAVEFRONT_FAST_MATH", "0") == "1"})


@wp.kernel
def wf_start(cam: CameraData, width: int, height: int, spp_total: int, seed: int,
             states: wp.array[PathState], queue: wp.array[wp.int32], count: wp.array[wp.int32]):
    """Every pixel's first camera path; slot = the tiled thread index, as the megakernel maps it."""
    s = wp.tid()
    pix = tile_pixel(s, width, height)
    if pix < 0:
        return
    states[s] = camera_sample(cam, width, height, pix, seed, pix * spp_total)
    queue[wp.atomic_add(count, 0, 1)] = s


@wp.kernel
def wf_intersect(scene: SceneData, hair: HairData, queue: wp.array[wp.int32], states: wp.array[PathState],
                 hits: wp.array[PathHit]):
    s = queue[wp.tid()]
    hits[s] = path_intersect(scene, hair, states[s])


@wp.kernel
def wf_scatter(scene: SceneData, hair: HairData, prm: PathParams, queue: wp.array[wp.int32],
               states: wp.array[PathState], hits: wp.array[PathHit], shadows: wp.array[ShadowRay],
               shadow_queue: wp.array[wp.int32], shadow_count: wp.array[wp.int32], queue_shadows: int):
    s = queue[wp.tid()]
    st, sh = path_scatter(scene, hair, prm, states[s], hits[s])
    states[s] = st
    shadows[s] = sh
    if queue_shadows != 0 and sh.active != 0:
        shadow_queue[wp.atomic_add(shadow_count, 0, 1)] = s


@wp.kernel
def wf_shadow(scene: SceneData, hair: HairData, shadow_queue: wp.array[wp.int32], shadow_count: wp.array[wp.int32],
              shadows: wp.array[ShadowRay]):
    """The queued shadow rays (launched over every live path: the queue's length stays on the
    device); a blocked one is switched off."""
    i = wp.tid()
    if i >= shadow_count[0]:
        return
    s = shadow_queue[i]
    if shadow_blocked(scene, hair, shadows[s]):
        shadows[s] = ShadowRay()


@wp.func
def ray_order_key(o: wp.vec3, d: wp.vec3, lo: wp.vec3, inv_extent: wp.vec3) -> wp.int32:
    """Direction octant in the top 3 bits, then the origin's 27-bit Morton code (clamped to the box)."""
    octant = wp.int32(0)
    if d[0] < 0.0:
        octant = octant | 1
    if d[1] < 0.0:
        octant = octant | 2
    if d[2] < 0.0:
        octant = octant | 4
    q = wp.cw_mul(o - lo, inv_extent) * 511.0  # 9 bits per axis
    x = spread_bits(wp.int64(wp.clamp(q[0], 0.0, 511.0)))
    y = spread_bits(wp.int64(wp.clamp(q[1], 0.0, 511.0)))
    z = spread_bits(wp.int64(wp.clamp(q[2], 0.0, 511.0)))
    return (octant << 27) | wp.int32(x | (y << wp.int64(1)) | (z << wp.int64(2)))


@wp.kernel
def wf_sort_keys(queue: wp.array[wp.int32], states: wp.array[PathState], lo: wp.vec3, inv_extent: wp.vec3,
                 keys: wp.array[wp.int32]):
    i = wp.tid()
    st = states[queue[i]]
    keys[i] = ray_order_key(st.o, st.d, lo, inv_extent)


@wp.kernel
def wf_resolve(
    scene: SceneData, hair: HairData, cam: CameraData, prm: PathParams, width: int, height: int, spp_total: int, seed: int,
    queue: wp.array[wp.int32], states: wp.array[PathState], shadows: wp.array[ShadowRay], tested: int, sample: wp.array[wp.int32],
    next_queue: wp.array[wp.int32], next_count: wp.array[wp.int32], film: HairFilm,
):
    """The next-event estimate (its shadow ray traced here unless wf_shadow `tested` it), then,
    for a finished path, the megakernel's accumulation and its pixel's next sample; live paths
    go to next_queue."""
    s = queue[wp.tid()]
    st = states[s]
    sh = shadows[s]
    if tested != 0:
        if sh.active != 0:
            st.r = add_at_depth(st.r, sh.L, sh.depth, prm.beta)
    else:
        st.r = shadow_resolve(scene, hair, prm, st.r, sh)
    if st.done != 0:
        pix = tile_pixel(s, width, height)
        film_add(film, pix, st.r)
        k = sample[s] + 1
        sample[s] = k
        if k >= spp_total:
            return
        st = camera_sample(cam, width, height, pix, seed, pix * spp_total + k)
    states[s] = st
    next_queue[wp.atomic_add(next_count, 0, 1)] = s


class StageTimer:
    """Per-kernel time of the waves, summed into `out` (None: off): mark(k) before stage k of
    `names` (the sort first, when the queue is sorted) and mark(len(names)) after the last."""

    STAGES = ("intersect", "scatter", "shadow", "resolve")

    def __init__(self, device, out: dict | None, sort: bool = False):
        self.out, self.cuda = out, wp.get_device(device).is_cuda
        self.names = (("sort",) if sort else ()) + self.STAGES
        if out is not None:
            out.update({k: 0.0 for k in self.names})
            self.marks = [wp.Event(device, enable_timing=True) if self.cuda else 0.0 for _ in range(len(self.names) + 1)]

    def mark(self, i: int) -> None:
        if self.out is not None:
            if self.cuda:
                wp.record_event(self.marks[i])
            else:
                self.marks[i] = time.perf_counter()

    def add(self) -> None:  # after the wave's host sync
        if self.out is not None:
            for k, name in enumerate(self.names):
                a, b = self.marks[k], self.marks[k + 1]
                self.out[name] += wp.get_event_elapsed_time(a, b) / 1e3 if self.cuda else b - a


def fibre_box(hair) -> tuple[wp.vec3, wp.vec3]:
    """The fibres' bounding box as (lower corner, 1 / extent) for ray_order_key."""
    if hair.segments == 0:
        return wp.vec3(0.0), wp.vec3(1.0)
    seg = hair.bvh.segments
    lo = np.minimum(seg.p0.min(axis=0), seg.p1.min(axis=0))
    ext = np.maximum(np.maximum(seg.p0.max(axis=0), seg.p1.max(axis=0)) - lo, 1e-6)
    return wp.vec3(*lo.tolist()), wp.vec3(*(1.0 / ext).tolist())


def trace_wavefront(dscene, hair, cam: CameraData, prm: PathParams, width: int, height: int, spp: int, seed: int,
                    film: HairFilm, on_wave=None,
                    stage_seconds: dict | None = None, shadow_queue: bool = True, sort_rays: bool = False) -> int:
    """All `spp` samples of every pixel into the megakernel's film; returns the number
    of waves. on_wave(live paths) is called after each wave (progress); stage_seconds, when
    given, receives each kernel's summed time (CUDA events; host clock on the CPU).
    shadow_queue: trace the shadow rays in a kernel of their own over a queue of the paths that
    cast one (else in wf_resolve, beside paths that cast none). sort_rays: reorder each wave's
    queue by ray_order_key first (the order changes no result: each slot owns its pixel)."""
    device = dscene.device
    slots = tiled_launch_dim(width, height)
    states = wp.empty(slots, dtype=PathState, device=device)
    hits = wp.empty(slots, dtype=PathHit, device=device)
    shadows = wp.empty(slots, dtype=ShadowRay, device=device)
    sample = wp.zeros(slots, dtype=wp.int32, device=device)
    # 2: shadow rays; the radix sort needs twice the length it sorts
    queues = [wp.empty(slots * (2 if sort_rays and i < 2 else 1), dtype=wp.int32, device=device) for i in range(3)]
    counts = [wp.zeros(1, dtype=wp.int32, device=device) for _ in range(3)]
    wp.launch(wf_start, dim=slots, device=device, inputs=[cam, width, height, spp, seed, states, queues[0], counts[0]])
    sq, sc, qs = queues[2], counts[2], int(shadow_queue)
    # Recorded launches, one set per queue parity: a wave only resizes them (little host time).
    waves_of = []
    for p in (0, 1):
        q, nq, nc = queues[p], queues[1 - p], counts[1 - p]
        waves_of.append((nc, [
            wp.launch(wf_intersect, dim=1, device=device, record_cmd=True, inputs=[dscene.data, hair.data, q, states, hits]),
            wp.launch(wf_scatter, dim=1, device=device, record_cmd=True,
                      inputs=[dscene.data, hair.data, prm, q, states, hits, shadows, sq, sc, qs]),
            wp.launch(wf_shadow, dim=1, device=device, record_cmd=True, inputs=[dscene.data, hair.data, sq, sc, shadows])
            if shadow_queue else None,
            wp.launch(wf_resolve, dim=1, device=device, record_cmd=True, inputs=[
                dscene.data, hair.data, cam, prm, width, height, spp, seed, q, states, shadows, qs, sample, nq, nc, film,
            ]),
        ]))
    timer = StageTimer(device, stage_seconds, sort_rays)
    if sort_rays:
        keys = wp.empty(2 * slots, dtype=wp.int32, device=device)
        lo, inv_extent = fibre_box(hair)
    live, waves = int(counts[0].numpy()[0]), 0
    while live > 0:
        nc, launches = waves_of[waves % 2]
        nc.zero_()
        sc.zero_()
        first = int(sort_rays)  # the stage index of wf_intersect
        if sort_rays:
            timer.mark(0)
            q = queues[waves % 2]
            wp.launch(wf_sort_keys, dim=live, device=device, inputs=[q, states, lo, inv_extent, keys])
            wp.utils.radix_sort_pairs(keys, q, live)
        timer.mark(first)
        for i, cmd in enumerate(launches):
            if cmd is not None:
                cmd.set_dim(live)
                cmd.launch()
            timer.mark(first + i + 1)
        live = int(nc.numpy()[0])  # the host waits for each wave: the next launch size
        timer.add()
        waves += 1
        if on_wave is not None:
            on_wave(live)
    return waves
