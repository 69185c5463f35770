"""Hair path tracer (`--method hair-pt`): meshes and fibres in one scene, NEE + BSDF sampling
with MIS, deep paths, and per pixel L, L' (depth <= beta) and E = L - L' from the same path.

Depth of a contribution = the number of scattering vertices on its path: an emitter seen by
the camera has depth 0, next-event estimation or an emitter hit after the first vertex has
depth 1, and so on. So `beta = 0` keeps only directly visible emitters in L', and
`beta >= max_depth` gives E = 0 exactly. `max_depth = 1` is direct lighting only, as in the
mesh reference PT (warp_ltc.reference), whose conventions this follows: counter-based RNG
`rand_init(seed, pixel * spp + sample)`, whole samples rejected (and counted) when not
finite, UsdLux lights are pure emitters that block nothing.

Hair vertices: exit and shadow rays start on the fibre axis and ignore their own strand for
one diameter (warp_hair.curves). Hair has no normal, so NEE tests no hemisphere and
hair_bsdf_eval already carries the cosine. Shadow rays test the curves, then the mesh BVH.

Russian roulette starts only after `rr_start` vertices (default 8) and survives with the
throughput's largest channel, so bright paths (throughput >= 1, e.g. blond hair, where most
energy sits at high depth) are never cut; dark paths die once they stop mattering.
"""

from __future__ import annotations

import os
import time

import numpy as np
import warp as wp

from usd_scenes.device import SceneData
from warp_ltc import occupancy
from warp_ltc.camera import CameraData, camera_data, camera_ray_dir, tile_pixel, tiled_launch_dim
from .hair_device import DeviceHair, HairData
from .path_vertex import HIT_HAIR, PathParams, PathResult, PathState, path_begin, path_step



@wp.func
def camera_sample(cam: CameraData, width: int, height: int, pix: int, seed: int, sample: int) -> PathState:
    """A camera path's start: jittered in the pixel, from the near plane to the far one."""
    rng = wp.rand_init(seed, sample)
    d = camera_ray_dir(cam, float(pix % width) + wp.randf(rng), float(pix // width) + wp.randf(rng), width, height)
    cos_f = wp.dot(d, cam.forward)
    return path_begin(cam.origin + (cam.near / cos_f) * d, d, (cam.far - cam.near) / cos_f, rng)


@wp.struct
class HairFilm:
    """Per-pixel sums over a render's finished paths, and its counters."""
    accum: wp.array[wp.vec3]  # L
    accum_lp: wp.array[wp.vec3]  # L'
    accum_e: wp.array[wp.vec3]  # E
    accum_sq: wp.array[wp.vec3]  # L^2 (variance)
    hair_hits: wp.array[wp.int32]  # camera rays whose first hit is a fibre
    rays: wp.array[wp.int64]
    path_len: wp.array[wp.int64]  # paths per number of scattering vertices
    counters: wp.array[wp.int32]  # rejected (non-finite) samples, Russian-roulette kills


@wp.func
def film_add(film: HairFilm, pix: int, r: PathResult):
    """One finished path of pixel pix (a whole sample is rejected, and counted, when not finite)."""
    L = r.lp + r.e
    film.rays[pix] = film.rays[pix] + wp.int64(r.rays)
    wp.atomic_add(film.path_len, r.depth, wp.int64(1))
    if r.rr_killed != 0:
        wp.atomic_add(film.counters, 1, 1)
    if r.first == HIT_HAIR:
        film.hair_hits[pix] = film.hair_hits[pix] + 1
    if wp.isfinite(L):
        film.accum[pix] = film.accum[pix] + L
        film.accum_lp[pix] = film.accum_lp[pix] + r.lp
        film.accum_e[pix] = film.accum_e[pix] + r.e
        film.accum_sq[pix] = film.accum_sq[pix] + wp.cw_mul(L, L)
    else:
        wp.atomic_add(film.counters, 0, 1)


@wp.func
def next_pixel(work: wp.array[wp.int32], slots: int, width: int, height: int) -> int:
    """The next pixel of the shared work counter (tiled order), or -1 once every slot is taken."""
    pix = int(-1)
    item = int(0)
    while pix < 0 and item < slots:
        item = wp.atomic_add(work, 0, 1)
        if item < slots:
            pix = tile_pixel(item, width, height)
    return pix


def hair_pt_kernel_body(
    scene: SceneData, hair: HairData, cam: CameraData, prm: PathParams, width: int, height: int,
    spp_total: int, sample0: int, samples: int, seed: int, film: HairFilm, work: wp.array[wp.int32], slots: int,
):
    """`samples` paths of a pixel, one vertex per loop iteration: a lane whose path ends starts
    its next sample at once (path regeneration, see warp_hair.path_vertex). With PERSISTENT, a
    lane whose pixel is done takes the next one from the `work` counter, so that lanes and blocks
    stay busy until the launch's last pixels; each pixel's samples still run in order in one
    thread, so the image is the same."""
    if wp.static(PERSISTENT):
        pix = next_pixel(work, slots, width, height)
        s = int(0)
        if pix >= 0:
            st = camera_sample(cam, width, height, pix, seed, pix * spp_total + sample0)
            while pix >= 0:
                st = path_step(scene, hair, prm, st)
                if st.done != 0:
                    film_add(film, pix, st.r)
                    s += 1
                    if s >= samples:
                        s = 0
                        pix = next_pixel(work, slots, width, height)
                    if pix >= 0:
                        st = camera_sample(cam, width, height, pix, seed, pix * spp_total + sample0 + s)
    else:
        pix = tile_pixel(wp.tid(), width, height)
        if pix < 0:
            return
        s = int(0)
        st = camera_sample(cam, width, height, pix, seed, pix * spp_total + sample0)
        while s < samples:
            st = path_step(scene, hair, prm, st)
            if st.done != 0:
                film_add(film, pix, st.r)
                s += 1
                if s < samples:
                    st = camera_sample(cam, width, height, pix, seed, pix * spp_total + sample0 + s)


def hair_pt_kernel() -> wp.Kernel:
    """hair_pt_kernel_body compiled with the register cap occupancy.CAPS["hair_pt"] and the
    module options occupancy.OPTIONS["hair_pt"] (CUDA fast_math: 1.66x on the H100 frame, the
    same image to 1e-5 and the furnace at 1; the CPU ignores it) hold now."""
    return occupancy.capped_kernel("hair_pt", hair_pt_kernel_body)


# ------------------------------------------------------------------------------ host API

HAIR_MIN_DEPTH = 100
RR_START = 8
# WARP_PBR_PERSISTENT=1: threads take pixels from a shared counter until none is left (A/B switch
# for a GPU run, session 27: not timed). On the CPU, whose launch runs one thread after another,
# the first thread then renders every pixel.
PERSISTENT = os.environ.get("WARP_PBR_PERSISTENT", "0") == "1"
SAMPLES_PER_LAUNCH = 64  # paths per pixel per launch (path regeneration); H100, 81f26c5: 4.51 s, 4.62 s at 16
TRACERS = ("megakernel", "wavefront", "wavefront-fused", "wavefront-sorted")  # the same images; warp_hair.wavefront says how they differ


def render_hair_pt(
    dscene, hair: DeviceHair, camera, width: int, height: int, spp: int = 16, seed: int = 0,
    max_depth: int = HAIR_MIN_DEPTH, beta: int = 5, rr_start: int = RR_START, samples_per_launch: int = SAMPLES_PER_LAUNCH,
    progress: bool = False, tracer: str = "megakernel", profile: bool = False,
) -> tuple[np.ndarray, dict]:
    """Accumulate `spp` paths per pixel; returns the (H, W, 3) mean of L and stats with the
    private per-pixel arrays "_L_prime", "_E" (same paths as L), "_variance_of_mean" and
    "_hair_coverage" (fraction of camera rays whose first hit is a fibre), plus
    "path_length_histogram" (paths per number of scattering vertices, 0..max_depth).
    tracer: "megakernel" (samples_per_launch paths per pixel per launch), "wavefront" (one
    kernel per stage, warp_hair.wavefront; samples_per_launch unused; profile: its per-kernel
    times in stats["stage_seconds"]) or "wavefront-fused" (shadow rays traced in the
    bookkeeping kernel) or "wavefront-sorted" (each wave's rays reordered before traversal)."""
    if tracer not in TRACERS:
        raise ValueError(f"hair-pt: tracer {tracer!r} is not one of {TRACERS}")
    from warp_ltc.reference import progress_bar  # tqdm only when shown

    device = dscene.device
    n = width * height
    z3 = lambda: wp.zeros(n, dtype=wp.vec3, device=device)  # noqa: E731
    accum, accum_lp, accum_e, accum_sq = z3(), z3(), z3(), z3()
    hair_hits = wp.zeros(n, dtype=wp.int32, device=device)
    rays = wp.zeros(n, dtype=wp.int64, device=device)
    path_len = wp.zeros(max_depth + 2, dtype=wp.int64, device=device)
    counters = wp.zeros(2, dtype=wp.int32, device=device)  # rejected samples, Russian-roulette kills
    film = HairFilm()
    film.accum, film.accum_lp, film.accum_e, film.accum_sq = accum, accum_lp, accum_e, accum_sq
    film.hair_hits, film.rays, film.path_len, film.counters = hair_hits, rays, path_len, counters
    prm = PathParams()
    prm.max_depth, prm.beta, prm.rr_start = int(max_depth), int(beta), int(rr_start)
    cam = camera_data(camera, width, height)
    bar = progress_bar(spp, "hair-pt", progress)
    t0 = time.perf_counter()
    waves, stage_seconds = None, ({} if profile else None)
    if tracer.startswith("wavefront"):
        from .wavefront import trace_wavefront

        waves = trace_wavefront(dscene, hair, cam, prm, width, height, spp, seed, film,
                                stage_seconds=stage_seconds, shadow_queue=tracer != "wavefront-fused",
                                sort_rays=tracer == "wavefront-sorted")
        bar.update(spp)
    else:
        kernel = hair_pt_kernel()
        # wp.launch uses 256 threads per block unless told, whatever the kernel was built for
        # (occupancy.OPTIONS); the CPU keeps Warp's one-thread blocks.
        block_dim = kernel.module.options["block_dim"] if wp.get_device(device).is_cuda else None
        slots = tiled_launch_dim(width, height)
        work = wp.zeros(1, dtype=wp.int32, device=device)
        # Persistent threads: as many as can be resident (2048 a Hopper SM), else one per slot.
        dim = min(slots, wp.get_device(device).sm_count * 2048) if PERSISTENT and wp.get_device(device).is_cuda else slots
        done = 0
        while done < spp:
            k = min(samples_per_launch, spp - done)
            work.zero_()
            wp.launch(kernel, dim=dim, device=device, block_dim=block_dim, inputs=[
                dscene.data, hair.data, cam, prm, width, height, spp, done, k, seed, film, work, slots,
            ])
            done += k
            bar.update(k)
    wp.synchronize_device(device)
    bar.close()
    seconds = time.perf_counter() - t0
    shape = (height, width, 3)
    img = (accum.numpy().astype(np.float64) / spp).reshape(shape)
    var = np.maximum(accum_sq.numpy().reshape(shape) / spp - img * img, 0.0) / max(spp - 1, 1)
    hist = path_len.numpy()[: max_depth + 1]
    total_rays = int(rays.numpy().sum())
    rejected, rr_kills = (int(x) for x in counters.numpy())
    stats = {
        "seconds": seconds, "rays": total_rays, "rays_per_second": total_rays / max(seconds, 1e-12),
        "samples_per_second": n * spp / max(seconds, 1e-12), "rejected_samples": rejected, "rr_kills": rr_kills,
        "max_depth": int(max_depth), "beta": int(beta), "rr_start": int(rr_start), "tracer": tracer, "waves": waves,
        "stage_seconds": stage_seconds,
        "path_length_histogram": hist.tolist(),
        "mean_path_length": float((hist * np.arange(len(hist))).sum() / max(hist.sum(), 1)),
        "_L_prime": (accum_lp.numpy().astype(np.float64) / spp).reshape(shape).astype(np.float32),
        "_E": (accum_e.numpy().astype(np.float64) / spp).reshape(shape).astype(np.float32),
        "_variance_of_mean": var.astype(np.float32),
        "_hair_coverage": (hair_hits.numpy() / spp).reshape(height, width).astype(np.float32),
    }
    return img.astype(np.float32), stats


def hair_pixel_mean(img: np.ndarray, stats: dict, channel: int = 1) -> tuple[float, float, int]:
    """(mean, its standard error, count) over the pixels whose camera rays mostly hit fibres, from
    render_hair_pt's image and stats: the hair furnace's measure (it must converge to the dome)."""
    hair = stats["_hair_coverage"] > 0.5
    n = int(hair.sum())
    se = float(np.sqrt(stats["_variance_of_mean"][hair, channel].sum()) / max(n, 1))
    return float(img[hair, channel].mean()) if n else float("nan"), se, n
