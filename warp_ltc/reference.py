"""Reference path tracer: the unbiased ground truth for every analytic method.

Next-event estimation from every light type (solid-angle sampling for rectangles and
spheres) combined with BSDF sampling by the power heuristic; lights found by BSDF rays count
with their MIS weight. Russian roulette from the fourth vertex on. `max_depth = 1` is direct
lighting only, exactly what the analytic methods compute.
"""

from __future__ import annotations

import time

import numpy as np
import warp as wp

from usd_scenes.device import DeviceScene, SceneData
from .camera import CameraData, camera_data, camera_ray_dir, tile_pixel, tiled_launch_dim
from . import occupancy
from .emitters import (
    dome_pdf, dome_radiance, emission_along_ray, farthest_light_hit, light_radiance, light_select_pdf,
    mesh_light_pdf, sample_one_light, upper_bound,
)
from .light_sampling_base import INF, DirectSample
from .material import preview_bounce, preview_eval, preview_pdf
from .sampling import power_heuristic
from .surface import SurfaceHit, spawn_origin, surface_hit, to_local

MIS_BOTH = 0  # light sampling + BSDF sampling, power heuristic
MIS_LIGHT_ONLY = 1
MIS_BSDF_ONLY = 2
RR_START = 3


@wp.func
def dome_along_ray(scene: SceneData, d: wp.vec3, pdf_bsdf: float, use_mis: int) -> wp.vec3:
    """The dome's radiance for an escaping ray (zero without a dome), MIS-weighted as
    emission_along_ray."""
    if scene.dome < 0:
        return wp.vec3(0.0, 0.0, 0.0)
    w = float(1.0)
    if use_mis != 0:
        w = power_heuristic(pdf_bsdf, light_select_pdf(scene, scene.dome) * dome_pdf(scene, d))
    return dome_radiance(scene, d) * w


@wp.func
def direct_light(scene: SceneData, hit: SurfaceHit, m_idx: int, wo: wp.vec3, u: wp.vec4, mis_mode: int) -> DirectSample:
    """One light sample, MIS-weighted, for a surface hit (Warp funcs take the RNG state by
    value, so the caller passes the uniforms)."""
    r = DirectSample()  # zero: no contribution, no ray
    li = upper_bound(scene.light_cdf, 1, scene.num_lights + 1, u[0]) - 1
    # Sample from the hit itself so the estimate is for that point; only the shadow ray
    # starts from the offset origin.
    ls = sample_one_light(scene, li, hit.p, u[1], u[2], u[3])
    if ls.pdf <= 0.0 or wp.dot(ls.wi, hit.ng) <= 0.0:
        return r
    m = scene.materials[m_idx]
    wi = to_local(hit, ls.wi)
    f = preview_eval(m, wo, wi)
    if f[0] + f[1] + f[2] <= 0.0:
        return r
    # The shadow ray starts at the offset origin, so measure the distance from there and
    # stop short of the light's own surface (mesh lights are geometry in the BVH).
    o = spawn_origin(hit)
    t_max = wp.where(ls.dist >= INF, INF, (ls.dist - wp.dot(o - hit.p, ls.wi)) * (1.0 - 1.0e-4))
    r.traced = 1
    if wp.mesh_query_ray_anyhit(scene.mesh, o, ls.wi, t_max):
        return r
    pdf_l = light_select_pdf(scene, li) * ls.pdf
    w = float(1.0)
    if mis_mode == MIS_BOTH:
        w = power_heuristic(pdf_l, preview_pdf(m, wo, wi))
    r.L = wp.cw_mul(f, light_radiance(scene, li, ls.wi)) * (wi[2] * w / pdf_l)
    return r


def pt_kernel_body(
    scene: SceneData, cam: CameraData, width: int, height: int, spp_total: int, sample0: int,
    samples: int, seed: int, max_depth: int, mis_mode: int,
    accum: wp.array[wp.vec3], accum_sq: wp.array[wp.vec3], rays: wp.array2d[wp.int64], rejected: wp.array[wp.int32],
):
    """rays[pix] counts the rays traced: camera, shadow (only those cast), BSDF-sampled."""
    pix = tile_pixel(wp.tid(), width, height)
    if pix < 0:
        return
    px = pix % width
    py = pix // width
    total = wp.vec3(0.0, 0.0, 0.0)
    total_sq = wp.vec3(0.0, 0.0, 0.0)
    n_camera = int(0)
    n_shadow = int(0)
    n_bsdf = int(0)
    for s in range(samples):
        rng = wp.rand_init(seed, pix * spp_total + sample0 + s)
        d = camera_ray_dir(cam, float(px) + wp.randf(rng), float(py) + wp.randf(rng), width, height)
        cos_f = wp.dot(d, cam.forward)
        o = cam.origin + (cam.near / cos_f) * d
        t_far = (cam.far - cam.near) / cos_f
        L = wp.vec3(0.0, 0.0, 0.0)
        beta = wp.vec3(1.0, 1.0, 1.0)
        pdf_prev = float(0.0)
        for bounce in range(max_depth + 1):
            # Weight of emitters found by this ray: 1 for camera rays, else MIS or strategy.
            use_mis = wp.where(bounce > 0 and mis_mode == MIS_BOTH, 1, 0)
            skip_emit = bounce > 0 and mis_mode == MIS_LIGHT_ONLY
            if bounce > 0 and bounce == max_depth and scene.num_emit_tris == 0:
                # The last ray only gathers emission, and no triangle emits: a visibility
                # query to the farthest light it meets (or to infinity under a dome) decides
                # it; only a blocked ray needs the closest hit below.
                if skip_emit:
                    break
                t_reach = wp.where(scene.dome >= 0, INF, farthest_light_hit(scene, o, d))
                if t_reach <= 0.0:
                    break
                n_bsdf += 1
                if not wp.mesh_query_ray_anyhit(scene.mesh, o, d, t_reach):
                    L += wp.cw_mul(beta, emission_along_ray(scene, o, d, INF, pdf_prev, use_mis) + dome_along_ray(scene, d, pdf_prev, use_mis))
                    break
            q = wp.mesh_query_ray(scene.mesh, o, d, wp.where(bounce == 0, t_far, INF))
            if bounce == 0:
                n_camera += 1
            else:
                n_bsdf += 1
            t_hit = wp.where(q.result, q.t, INF)
            if not skip_emit:
                L += wp.cw_mul(beta, emission_along_ray(scene, o, d, t_hit, pdf_prev, use_mis))
            if not q.result:
                if not skip_emit:
                    L += wp.cw_mul(beta, dome_along_ray(scene, d, pdf_prev, use_mis))
                break
            hit = surface_hit(scene, o, d, q.t, q.face, q.u, q.v, q.normal)
            li = scene.tri_light[q.face]
            if li >= 0 and not skip_emit and (hit.front == 1 or scene.lights[li].two_sided != 0):
                w = float(1.0)
                if use_mis != 0:
                    w = power_heuristic(pdf_prev, light_select_pdf(scene, li) * mesh_light_pdf(scene.lights[li], d, q.t, hit.ng))
                L += wp.cw_mul(beta, scene.lights[li].radiance) * w
            if bounce == max_depth:
                break
            wo = to_local(hit, -d)
            m_idx = scene.tri_material[q.face]
            p = spawn_origin(hit)
            if scene.num_lights > 0 and mis_mode != MIS_BSDF_ONLY:
                u = wp.vec4(wp.randf(rng), wp.randf(rng), wp.randf(rng), wp.randf(rng))
                ds = direct_light(scene, hit, m_idx, wo, u, mis_mode)
                L += wp.cw_mul(beta, ds.L)
                n_shadow += ds.traced
            bn = preview_bounce(scene.materials[m_idx], wo, hit.t, hit.b, hit.ns, hit.ng, wp.randf(rng), wp.randf(rng), wp.randf(rng))
            if bn.pdf <= 0.0:
                break
            beta = wp.cw_mul(beta, bn.weight)
            pdf_prev = bn.pdf
            if bounce + 1 >= RR_START:
                survive = wp.min(wp.max(wp.max(beta[0], beta[1]), beta[2]), 1.0)
                if wp.randf(rng) >= survive:
                    break
                beta = beta / survive
            o = p
            d = bn.wi
        if wp.isfinite(L):
            total += L
            total_sq += wp.cw_mul(L, L)
        else:
            wp.atomic_add(rejected, 0, 1)
    accum[pix] = accum[pix] + total
    accum_sq[pix] = accum_sq[pix] + total_sq
    rays[pix, 0] = rays[pix, 0] + wp.int64(n_camera)
    rays[pix, 1] = rays[pix, 1] + wp.int64(n_shadow)
    rays[pix, 2] = rays[pix, 2] + wp.int64(n_bsdf)


def pt_kernel() -> wp.Kernel:
    """pt_kernel_body compiled with the register cap occupancy.CAPS["pt"] holds now."""
    return occupancy.capped_kernel("pt", pt_kernel_body)


def progress_bar(total: int, desc: str, enabled: bool):
    """tqdm when shown; a no-op otherwise, so batch jobs need not import it."""
    if enabled:
        from tqdm.auto import tqdm

        return tqdm(total=total, unit="spp", desc=desc, leave=False)

    class _Quiet:
        def update(self, n):
            pass

        def close(self):
            pass

    return _Quiet()


def render_pt(
    dscene: DeviceScene, camera, width: int, height: int, spp: int = 16, seed: int = 0,
    max_depth: int = 8, mis_mode: int = MIS_BOTH, progress: bool = True, samples_per_launch: int = 1,
) -> tuple[np.ndarray, dict]:
    """Progressively accumulate `spp` samples per pixel; returns the (H, W, 3) mean and stats.

    Samples with a non-finite value are dropped and counted in stats["rejected_samples"]."""
    device = dscene.device
    n = width * height
    accum = wp.zeros(n, dtype=wp.vec3, device=device)
    accum_sq = wp.zeros(n, dtype=wp.vec3, device=device)
    rays = wp.zeros((n, 3), dtype=wp.int64, device=device)
    rejected = wp.zeros(1, dtype=wp.int32, device=device)
    cam = camera_data(camera, width, height)
    kernel = pt_kernel()
    t0 = time.perf_counter()
    bar = progress_bar(spp, "pt", progress)
    done = 0
    while done < spp:
        k = min(samples_per_launch, spp - done)
        wp.launch(kernel, dim=tiled_launch_dim(width, height), device=device, inputs=[
            dscene.data, cam, width, height, spp, done, k, seed, max_depth, mis_mode, accum, accum_sq, rays, rejected,
        ])
        done += k
        bar.update(k)
    wp.synchronize_device(device)
    bar.close()
    seconds = time.perf_counter() - t0
    mean = accum.numpy().astype(np.float64) / spp
    # Per-pixel variance of the mean (for error bars); private key, kept out of --json.
    var = np.maximum(accum_sq.numpy() / spp - mean * mean, 0.0) / max(spp - 1, 1)
    img = mean.reshape(height, width, 3).astype(np.float32)
    by_kind = rays.numpy().sum(0)
    total_rays = int(by_kind.sum())
    stats = {
        "seconds": seconds, "rays": total_rays, "rays_per_second": total_rays / max(seconds, 1e-12),
        "rays_by_kind": {k: int(v) for k, v in zip(("camera", "shadow", "bsdf"), by_kind)},
        "samples_per_second": n * spp / max(seconds, 1e-12), "rejected_samples": int(rejected.numpy()[0]),
        "_variance_of_mean": var.reshape(height, width, 3),
    }
    return img, stats
