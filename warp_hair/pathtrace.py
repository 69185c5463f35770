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
hair_bsdf_eval already carries the cosine. Shadow rays test both the mesh BVH and the curves.

Russian roulette starts only after `rr_start` vertices (default 8) and survives with the
throughput's largest channel, so bright paths (throughput >= 1, e.g. blond hair, where most
energy sits at high depth) are never cut; dark paths die once they stop mattering.
"""

from __future__ import annotations

import time

import numpy as np
import warp as wp

from usd_scenes.device import SceneData
from warp_ltc import occupancy
from warp_ltc.camera import CameraData, camera_data, camera_ray_dir, tile_pixel, tiled_launch_dim
from warp_ltc.emitters import (
    dome_pdf, dome_radiance, emission_along_ray, light_radiance, light_select_pdf, mesh_light_pdf,
    sample_one_light, upper_bound,
)
from warp_ltc.light_sampling import INF
from warp_ltc.light_sampling_base import DirectSample
from warp_ltc.material import preview_bounce, preview_eval, preview_pdf
from warp_ltc.sampling import power_heuristic
from warp_ltc.surface import SurfaceHit, spawn_origin, surface_hit, to_local
from .bsdf import HairBSDF, hair_bsdf_eval_pdf, hair_bsdf_sample, hair_bsdf_setup, hair_frame
from .curves import CurveHit, curves_any_hit, curves_closest_hit
from .hair_device import DeviceHair, HairData

HIT_MISS = wp.constant(0)
HIT_MESH = wp.constant(1)
HIT_HAIR = wp.constant(2)


@wp.struct
class PathParams:
    max_depth: int
    beta: int  # contributions of depth <= beta go to L', the rest to E
    rr_start: int  # first vertex index at which Russian roulette may end the path
    record: int  # bounce whose hit fills PathResult.x1/w1/t1/thr1/kind1 (0: the primary hit)


@wp.struct
class PathResult:
    lp: wp.vec3  # L': depth <= beta
    e: wp.vec3  # E: depth > beta (L = lp + e)
    depth: int  # scattering vertices visited
    rays: int  # closest-hit queries (mesh and curves along one ray count once) + shadow rays cast
    first: int  # HIT_MISS, HIT_MESH or HIT_HAIR for the camera ray
    rr_killed: int  # 1 when Russian roulette ended the path
    # The hit found at bounce prm.record (bounce 0: the camera ray's hit x1), for the learned
    # methods: hair-neural queries sigma(x1, w1, t1); NRC (record = beta) queries its cache there
    # and weights it by thr1. On a fibre x1 is the axis point and t1 the unit tangent; on a mesh
    # x1 is the surface point and t1 the shading normal. Untouched (zeros) when not reached.
    x1: wp.vec3
    w1: wp.vec3  # -d: towards the previous vertex (the camera at bounce 0)
    t1: wp.vec3
    thr1: wp.vec3  # path throughput arriving at that hit (1 at bounce 0)
    kind1: int  # HIT_MISS, HIT_MESH or HIT_HAIR (HIT_MISS also when the path ended earlier)


@wp.func
def occluded(scene: SceneData, hair: HairData, p: wp.vec3, wi: wp.vec3, dist: float, strand: int, ignore_t: float) -> bool:
    t_max = wp.where(dist >= INF, INF, dist * (1.0 - 1.0e-5))
    if wp.mesh_query_ray_anyhit(scene.mesh, p, wi, t_max):
        return True
    if hair.enabled != 0:
        return curves_any_hit(hair.curves, p, wi, 0.0, t_max, strand, ignore_t)
    return False


@wp.func
def nee_mesh(scene: SceneData, hair: HairData, hit: SurfaceHit, m_idx: int, wo: wp.vec3, u: wp.vec4) -> DirectSample:
    """One MIS-weighted light sample at a mesh vertex (the caller passes the uniforms); traced
    is 1 where a shadow ray was cast."""
    r = DirectSample()
    li = upper_bound(scene.light_cdf, 1, scene.num_lights + 1, u[0]) - 1
    ls = sample_one_light(scene, li, hit.p, u[1], u[2], u[3])
    if ls.pdf <= 0.0 or wp.dot(ls.wi, hit.ng) <= 0.0:
        return r
    m = scene.materials[m_idx]
    wi = to_local(hit, ls.wi)
    f = preview_eval(m, wo, wi)
    if f[0] + f[1] + f[2] <= 0.0:
        return r
    r.traced = 1
    if occluded(scene, hair, spawn_origin(hit), ls.wi, ls.dist, -1, 0.0):
        return r
    pdf_l = light_select_pdf(scene, li) * ls.pdf
    w = power_heuristic(pdf_l, preview_pdf(m, wo, wi))
    r.L = wp.cw_mul(f, light_radiance(scene, li, ls.wi)) * (wi[2] * w / pdf_l)
    return r


@wp.func
def nee_hair(scene: SceneData, hair: HairData, ch: CurveHit, b: HairBSDF, frame: wp.mat33, wo: wp.vec3,
             u: wp.vec4) -> DirectSample:
    """One MIS-weighted light sample at a fibre vertex; f already includes the cosine."""
    r = DirectSample()
    li = upper_bound(scene.light_cdf, 1, scene.num_lights + 1, u[0]) - 1
    ls = sample_one_light(scene, li, ch.axis, u[1], u[2], u[3])
    if ls.pdf <= 0.0:
        return r
    fp = hair_bsdf_eval_pdf(b, wo, frame * ls.wi)
    f = wp.vec3(fp[0], fp[1], fp[2])
    if f[0] + f[1] + f[2] <= 0.0:
        return r
    r.traced = 1
    if occluded(scene, hair, ch.axis, ls.wi, ls.dist, ch.strand, 2.0 * ch.radius):
        return r
    pdf_l = light_select_pdf(scene, li) * ls.pdf
    r.L = wp.cw_mul(f, light_radiance(scene, li, ls.wi)) * (power_heuristic(pdf_l, fp[3]) / pdf_l)
    return r


@wp.func
def add_at_depth(r: PathResult, c: wp.vec3, depth: int, beta: int) -> PathResult:
    if depth <= beta:
        r.lp += c
    else:
        r.e += c
    return r


@wp.func
def trace_path(scene: SceneData, hair: HairData, prm: PathParams, o_in: wp.vec3, d_in: wp.vec3, t_far: float,
               rng_in: wp.uint32) -> PathResult:
    """One camera path; the neural method (issue 8) reuses it for its full-path targets."""
    rng = rng_in
    o = o_in
    d = d_in
    r = PathResult()
    r.first = HIT_MISS
    thr = wp.vec3(1.0)
    pdf_prev = float(0.0)
    strand = int(-1)  # self-intersection avoidance for rays leaving a fibre
    ignore_t = float(0.0)
    for bounce in range(prm.max_depth + 1):
        r.depth = bounce
        use_mis = wp.where(bounce > 0, 1, 0)
        q = wp.mesh_query_ray(scene.mesh, o, d, wp.where(bounce == 0, t_far, INF))
        t_hit = wp.where(q.result, q.t, wp.where(bounce == 0, t_far, INF))
        ch = CurveHit()
        ch.seg = -1
        if hair.enabled != 0:
            ch = curves_closest_hit(hair.curves, o, d, 0.0, t_hit, strand, ignore_t)
        r.rays += 1
        kind = wp.where(ch.seg >= 0, HIT_HAIR, wp.where(q.result, HIT_MESH, HIT_MISS))
        if ch.seg >= 0:
            t_hit = ch.t
        if bounce == 0:
            r.first = kind
        if bounce == prm.record:
            r.kind1 = kind
            r.w1 = -d
            r.thr1 = thr
            if kind == HIT_HAIR:
                r.x1 = ch.axis
                r.t1 = ch.tangent
        r = add_at_depth(r, wp.cw_mul(thr, emission_along_ray(scene, o, d, t_hit, pdf_prev, use_mis)), bounce, prm.beta)
        if kind == HIT_MISS:
            if scene.dome >= 0:
                w = float(1.0)
                if use_mis != 0:
                    w = power_heuristic(pdf_prev, light_select_pdf(scene, scene.dome) * dome_pdf(scene, d))
                r = add_at_depth(r, wp.cw_mul(thr, dome_radiance(scene, d)) * w, bounce, prm.beta)
            break
        if kind == HIT_MESH:
            hit = surface_hit(scene, o, d, q.t, q.face, q.u, q.v, q.normal)
            if bounce == prm.record:
                r.x1 = hit.p
                r.t1 = hit.ns
            li = scene.tri_light[q.face]
            if li >= 0 and (hit.front == 1 or scene.lights[li].two_sided != 0):
                w = float(1.0)
                if use_mis != 0:
                    w = power_heuristic(pdf_prev, light_select_pdf(scene, li) * mesh_light_pdf(scene.lights[li], d, q.t, hit.ng))
                r = add_at_depth(r, wp.cw_mul(thr, scene.lights[li].radiance) * w, bounce, prm.beta)
            if bounce == prm.max_depth:
                break
            wo = to_local(hit, -d)
            m_idx = scene.tri_material[q.face]
            if scene.num_lights > 0:
                u = wp.vec4(wp.randf(rng), wp.randf(rng), wp.randf(rng), wp.randf(rng))
                ds = nee_mesh(scene, hair, hit, m_idx, wo, u)
                r = add_at_depth(r, wp.cw_mul(thr, ds.L), bounce + 1, prm.beta)
                r.rays += ds.traced
            bn = preview_bounce(scene.materials[m_idx], wo, hit.t, hit.b, hit.ns, hit.ng, wp.randf(rng), wp.randf(rng), wp.randf(rng))
            if bn.pdf <= 0.0:
                break
            thr = wp.cw_mul(thr, bn.weight)
            pdf_prev = bn.pdf
            o = spawn_origin(hit)
            d = bn.wi
            strand = -1
            ignore_t = 0.0
        else:
            if bounce == prm.max_depth:
                break
            frame = hair_frame(ch.tangent, -d)
            wo = frame * (-d)
            b = hair_bsdf_setup(hair.materials[ch.prim], ch.h)
            if scene.num_lights > 0:
                u = wp.vec4(wp.randf(rng), wp.randf(rng), wp.randf(rng), wp.randf(rng))
                ds = nee_hair(scene, hair, ch, b, frame, wo, u)
                r = add_at_depth(r, wp.cw_mul(thr, ds.L), bounce + 1, prm.beta)
                r.rays += ds.traced
            hs = hair_bsdf_sample(b, wo, wp.randf(rng), wp.vec2(wp.randf(rng), wp.randf(rng)))
            if hs.pdf <= 0.0:
                break
            thr = wp.cw_mul(thr, hs.f) / hs.pdf
            pdf_prev = hs.pdf
            o = ch.axis
            d = wp.normalize(wp.transpose(frame) * hs.wi)
            strand = ch.strand
            ignore_t = 2.0 * ch.radius
        if bounce + 1 >= prm.rr_start:
            survive = wp.min(wp.max(wp.max(thr[0], thr[1]), thr[2]), 1.0)
            if wp.randf(rng) >= survive:
                r.depth = bounce + 1
                r.rr_killed = 1
                break
            thr = thr / survive
    return r


def hair_pt_kernel_body(
    scene: SceneData, hair: HairData, cam: CameraData, prm: PathParams, width: int, height: int,
    spp_total: int, sample0: int, samples: int, seed: int,
    accum: wp.array[wp.vec3], accum_lp: wp.array[wp.vec3], accum_e: wp.array[wp.vec3], accum_sq: wp.array[wp.vec3],
    hair_hits: wp.array[wp.int32], rays: wp.array[wp.int64], path_len: wp.array[wp.int64], counters: wp.array[wp.int32],
):
    pix = tile_pixel(wp.tid(), width, height)
    if pix < 0:
        return
    px = pix % width
    py = pix // width
    for s in range(samples):
        rng = wp.rand_init(seed, pix * spp_total + sample0 + s)
        d = camera_ray_dir(cam, float(px) + wp.randf(rng), float(py) + wp.randf(rng), width, height)
        cos_f = wp.dot(d, cam.forward)
        r = trace_path(scene, hair, prm, cam.origin + (cam.near / cos_f) * d, d, (cam.far - cam.near) / cos_f, rng)
        L = r.lp + r.e
        rays[pix] = rays[pix] + wp.int64(r.rays)
        wp.atomic_add(path_len, r.depth, wp.int64(1))
        if r.rr_killed != 0:
            wp.atomic_add(counters, 1, 1)
        if r.first == HIT_HAIR:
            hair_hits[pix] = hair_hits[pix] + 1
        if wp.isfinite(L):
            accum[pix] = accum[pix] + L
            accum_lp[pix] = accum_lp[pix] + r.lp
            accum_e[pix] = accum_e[pix] + r.e
            accum_sq[pix] = accum_sq[pix] + wp.cw_mul(L, L)
        else:
            wp.atomic_add(counters, 0, 1)  # rejected samples


def hair_pt_kernel() -> wp.Kernel:
    """hair_pt_kernel_body compiled with the register cap occupancy.CAPS["hair_pt"] holds now."""
    return occupancy.capped_kernel("hair_pt", hair_pt_kernel_body)


# ------------------------------------------------------------------------------ host API

HAIR_MIN_DEPTH = 100
RR_START = 8


def render_hair_pt(
    dscene, hair: DeviceHair, camera, width: int, height: int, spp: int = 16, seed: int = 0,
    max_depth: int = HAIR_MIN_DEPTH, beta: int = 5, rr_start: int = RR_START, samples_per_launch: int = 1,
    progress: bool = False,
) -> tuple[np.ndarray, dict]:
    """Accumulate `spp` paths per pixel; returns the (H, W, 3) mean of L and stats with the
    private per-pixel arrays "_L_prime", "_E" (same paths as L), "_variance_of_mean" and
    "_hair_coverage" (fraction of camera rays whose first hit is a fibre), plus
    "path_length_histogram" (paths per number of scattering vertices, 0..max_depth)."""
    from warp_ltc.reference import progress_bar  # tqdm only when shown

    device = dscene.device
    n = width * height
    z3 = lambda: wp.zeros(n, dtype=wp.vec3, device=device)  # noqa: E731
    accum, accum_lp, accum_e, accum_sq = z3(), z3(), z3(), z3()
    hair_hits = wp.zeros(n, dtype=wp.int32, device=device)
    rays = wp.zeros(n, dtype=wp.int64, device=device)
    path_len = wp.zeros(max_depth + 2, dtype=wp.int64, device=device)
    counters = wp.zeros(2, dtype=wp.int32, device=device)  # rejected samples, Russian-roulette kills
    prm = PathParams()
    prm.max_depth, prm.beta, prm.rr_start = int(max_depth), int(beta), int(rr_start)
    cam = camera_data(camera, width, height)
    kernel = hair_pt_kernel()
    bar = progress_bar(spp, "hair-pt", progress)
    t0 = time.perf_counter()
    done = 0
    while done < spp:
        k = min(samples_per_launch, spp - done)
        wp.launch(kernel, dim=tiled_launch_dim(width, height), device=device, inputs=[
            dscene.data, hair.data, cam, prm, width, height, spp, done, k, seed,
            accum, accum_lp, accum_e, accum_sq, hair_hits, rays, path_len, counters,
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
        "max_depth": int(max_depth), "beta": int(beta), "rr_start": int(rr_start),
        "path_length_histogram": hist.tolist(),
        "mean_path_length": float((hist * np.arange(len(hist))).sum() / max(hist.sum(), 1)),
        "_L_prime": (accum_lp.numpy().astype(np.float64) / spp).reshape(shape).astype(np.float32),
        "_E": (accum_e.numpy().astype(np.float64) / spp).reshape(shape).astype(np.float32),
        "_variance_of_mean": var.astype(np.float32),
        "_hair_coverage": (hair_hits.numpy() / spp).reshape(height, width).astype(np.float32),
    }
    return img.astype(np.float32), stats
