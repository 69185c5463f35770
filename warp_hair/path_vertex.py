"""One hair path, vertex by vertex (`path_step`), for the hair path tracer (warp_hair.pathtrace,
whose docstring states the conventions) and the learned methods' full-path targets.

A path's whole state between vertices lives in PathState, so that a kernel can run one
vertex of every lane's path per loop iteration and start a lane's next sample as soon as its
path ends (path regeneration): the lanes of a warp then stay busy until all of their samples
are done, instead of idling while the longest of 32 paths finishes each sample.
`trace_path` runs one path to its end.
"""

import warp as wp

from usd_scenes.device import SceneData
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
from .hair_device import HairData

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


@wp.struct
class PathState:
    o: wp.vec3
    d: wp.vec3
    thr: wp.vec3  # path throughput
    pdf_prev: float  # solid-angle pdf of the last BSDF sample (MIS on emitters hit)
    t_far: float  # the camera ray's far end (bounce 0 only)
    strand: int  # self-intersection avoidance for rays leaving a fibre (-1: none)
    ignore_t: float
    bounce: int
    done: int
    rng: wp.uint32
    r: PathResult


@wp.func
def path_begin(o: wp.vec3, d: wp.vec3, t_far: float, rng: wp.uint32) -> PathState:
    st = PathState()
    st.o = o
    st.d = d
    st.thr = wp.vec3(1.0)
    st.t_far = t_far
    st.strand = -1
    st.rng = rng
    st.r.first = HIT_MISS
    return st


@wp.func
def path_end(st: PathState, r: PathResult) -> PathState:
    out = st
    out.r = r
    out.done = 1
    return out


@wp.func
def path_step(scene: SceneData, hair: HairData, prm: PathParams, st: PathState) -> PathState:
    """Trace the path's next ray and scatter at its hit (one vertex)."""
    bounce = st.bounce
    o = st.o
    d = st.d
    thr = st.thr
    pdf_prev = st.pdf_prev
    strand = st.strand
    ignore_t = st.ignore_t
    t_far = st.t_far
    rng = st.rng
    r = st.r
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
        return path_end(st, r)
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
            return path_end(st, r)
        wo = to_local(hit, -d)
        m_idx = scene.tri_material[q.face]
        if scene.num_lights > 0:
            u = wp.vec4(wp.randf(rng), wp.randf(rng), wp.randf(rng), wp.randf(rng))
            ds = nee_mesh(scene, hair, hit, m_idx, wo, u)
            r = add_at_depth(r, wp.cw_mul(thr, ds.L), bounce + 1, prm.beta)
            r.rays += ds.traced
        bn = preview_bounce(scene.materials[m_idx], wo, hit.t, hit.b, hit.ns, hit.ng, wp.randf(rng), wp.randf(rng), wp.randf(rng))
        if bn.pdf <= 0.0:
            return path_end(st, r)
        thr = wp.cw_mul(thr, bn.weight)
        pdf_prev = bn.pdf
        o = spawn_origin(hit)
        d = bn.wi
        strand = -1
        ignore_t = 0.0
    else:
        if bounce == prm.max_depth:
            return path_end(st, r)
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
            return path_end(st, r)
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
            return path_end(st, r)
        thr = thr / survive
    out = st
    out.o = o
    out.d = d
    out.thr = thr
    out.pdf_prev = pdf_prev
    out.strand = strand
    out.ignore_t = ignore_t
    out.rng = rng
    out.r = r
    out.bounce = bounce + 1
    out.done = wp.where(bounce + 1 > prm.max_depth, 1, 0)
    return out


@wp.func
def trace_path(scene: SceneData, hair: HairData, prm: PathParams, o: wp.vec3, d: wp.vec3, t_far: float,
               rng: wp.uint32) -> PathResult:
    """One camera path to its end (the learned methods' full-path targets)."""
    st = path_begin(o, d, t_far, rng)
    while st.done == 0:
        st = path_step(scene, hair, prm, st)
    return st.r
