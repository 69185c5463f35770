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
def occluded(scene: SceneData, hair: HairData, p: wp.vec3, wi: wp.vec3, dist: float, seg: int, ignore_t: float) -> bool:
    t_max = wp.where(dist >= INF, INF, dist * (1.0 - 1.0e-5))
    # Fibres first: in hair most shadow rays are blocked by a fibre near their start, which ends
    # the test before the mesh's traversal (H200 frame 2.79 against 3.07 s, RESULTS.md session 27).
    if hair.enabled != 0:
        if curves_any_hit(hair.curves, p, wi, 0.0, t_max, seg, ignore_t):
            return True
    return wp.mesh_query_ray_anyhit(scene.mesh, p, wi, t_max)


@wp.struct
class ShadowRay:
    """A next-event estimate waiting for its occlusion test (shadow_resolve): the wavefront
    tracer tests it in a kernel of its own."""
    o: wp.vec3
    d: wp.vec3
    dist: float
    seg: int  # the fibre segment the ray leaves (-1: a mesh vertex)
    ignore_t: float
    L: wp.vec3  # throughput x MIS-weighted light sample: what it adds when unoccluded
    depth: int
    active: int  # 1 where a shadow ray is cast


@wp.func
def nee_mesh(scene: SceneData, hit: SurfaceHit, m_idx: int, wo: wp.vec3, thr: wp.vec3, depth: int, u: wp.vec4) -> ShadowRay:
    """One MIS-weighted light sample at a mesh vertex (the caller passes the uniforms)."""
    sh = ShadowRay()
    li = upper_bound(scene.light_cdf, 1, scene.num_lights + 1, u[0]) - 1
    ls = sample_one_light(scene, li, hit.p, u[1], u[2], u[3])
    if ls.pdf <= 0.0 or wp.dot(ls.wi, hit.ng) <= 0.0:
        return sh
    m = scene.materials[m_idx]
    wi = to_local(hit, ls.wi)
    f = preview_eval(m, wo, wi)
    if f[0] + f[1] + f[2] <= 0.0:
        return sh
    pdf_l = light_select_pdf(scene, li) * ls.pdf
    w = power_heuristic(pdf_l, preview_pdf(m, wo, wi))
    sh.L = wp.cw_mul(thr, wp.cw_mul(f, light_radiance(scene, li, ls.wi)) * (wi[2] * w / pdf_l))
    sh.o = spawn_origin(hit)
    sh.d = ls.wi
    sh.dist = ls.dist
    sh.seg = -1
    sh.depth = depth
    sh.active = 1
    return sh


@wp.func
def nee_hair(scene: SceneData, hair: HairData, ch: CurveHit, b: HairBSDF, frame: wp.mat33, wo: wp.vec3,
             thr: wp.vec3, depth: int, u: wp.vec4) -> ShadowRay:
    """One MIS-weighted light sample at a fibre vertex; f already includes the cosine."""
    sh = ShadowRay()
    li = upper_bound(scene.light_cdf, 1, scene.num_lights + 1, u[0]) - 1
    ls = sample_one_light(scene, li, ch.axis, u[1], u[2], u[3])
    if ls.pdf <= 0.0:
        return sh
    fp = hair_bsdf_eval_pdf(b, wo, frame * ls.wi)
    f = wp.vec3(fp[0], fp[1], fp[2])
    if f[0] + f[1] + f[2] <= 0.0:
        return sh
    pdf_l = light_select_pdf(scene, li) * ls.pdf
    sh.L = wp.cw_mul(thr, wp.cw_mul(f, light_radiance(scene, li, ls.wi)) * (power_heuristic(pdf_l, fp[3]) / pdf_l))
    sh.o = ch.axis
    sh.d = ls.wi
    sh.dist = ls.dist
    sh.seg = ch.seg
    sh.ignore_t = 2.0 * ch.radius
    sh.depth = depth
    sh.active = 1
    return sh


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
    seg: int  # the fibre segment the ray leaves, for self-intersection and the traversal's start (-1: none)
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
    st.seg = -1
    st.rng = rng
    st.r.first = HIT_MISS
    return st


@wp.func
def path_end(st: PathState, r: PathResult) -> PathState:
    out = st
    out.r = r
    out.done = 1
    return out


@wp.struct
class PathHit:
    """What the path's next ray hit (path_intersect), for path_scatter."""
    kind: int  # HIT_MISS, HIT_MESH or HIT_HAIR
    t: float  # distance to the hit (the ray's far end on a miss)
    face: int  # mesh hit: mesh_query_ray's face, barycentrics and normal
    u: float
    v: float
    normal: wp.vec3
    ch: CurveHit


@wp.func
def path_intersect(scene: SceneData, hair: HairData, st: PathState) -> PathHit:
    """The closest mesh or fibre hit along the path's next ray."""
    h = PathHit()
    h.t = wp.where(st.bounce == 0, st.t_far, INF)
    h.ch.seg = -1
    # Fibres first, then the mesh only up to their hit: in hair most rays end on a nearby fibre,
    # which shortens the mesh's divergent traversal (H100 frame 2.79 against 2.93 s, RESULTS.md
    # session 28). The closest of the two either way.
    if hair.enabled != 0:
        h.ch = curves_closest_hit(hair.curves, st.o, st.d, 0.0, h.t, st.seg, st.ignore_t)
        if h.ch.seg >= 0:
            h.t = h.ch.t
    q = wp.mesh_query_ray(scene.mesh, st.o, st.d, h.t)
    h.kind = wp.where(q.result, HIT_MESH, wp.where(h.ch.seg >= 0, HIT_HAIR, HIT_MISS))
    if q.result:
        h.t = q.t
        h.face = q.face
        h.u = q.u
        h.v = q.v
        h.normal = q.normal
    return h


@wp.func
def path_scatter(scene: SceneData, hair: HairData, prm: PathParams, st: PathState, h: PathHit):
    """Scatter at the hit: emission, one next-event estimate (returned as a ShadowRay, still
    untested) and the next ray, or the path's end. Returns (PathState, ShadowRay)."""
    bounce = st.bounce
    d = st.d
    thr = st.thr
    pdf_prev = st.pdf_prev
    rng = st.rng
    r = st.r
    sh = ShadowRay()
    r.depth = bounce
    use_mis = wp.where(bounce > 0, 1, 0)
    r.rays += 1
    kind = h.kind
    ch = h.ch
    if bounce == 0:
        r.first = kind
    if bounce == prm.record:
        r.kind1 = kind
        r.w1 = -d
        r.thr1 = thr
        if kind == HIT_HAIR:
            r.x1 = ch.axis
            r.t1 = ch.tangent
    r = add_at_depth(r, wp.cw_mul(thr, emission_along_ray(scene, st.o, d, h.t, pdf_prev, use_mis)), bounce, prm.beta)
    if kind == HIT_MISS:
        if scene.dome >= 0:
            w = float(1.0)
            if use_mis != 0:
                w = power_heuristic(pdf_prev, light_select_pdf(scene, scene.dome) * dome_pdf(scene, d))
            r = add_at_depth(r, wp.cw_mul(thr, dome_radiance(scene, d)) * w, bounce, prm.beta)
        return path_end(st, r), sh
    o = st.o
    seg = int(-1)
    ignore_t = float(0.0)
    if kind == HIT_MESH:
        hit = surface_hit(scene, o, d, h.t, h.face, h.u, h.v, h.normal)
        if bounce == prm.record:
            r.x1 = hit.p
            r.t1 = hit.ns
        li = scene.tri_light[h.face]
        if li >= 0 and (hit.front == 1 or scene.lights[li].two_sided != 0):
            w = float(1.0)
            if use_mis != 0:
                w = power_heuristic(pdf_prev, light_select_pdf(scene, li) * mesh_light_pdf(scene.lights[li], d, h.t, hit.ng))
            r = add_at_depth(r, wp.cw_mul(thr, scene.lights[li].radiance) * w, bounce, prm.beta)
        if bounce == prm.max_depth:
            return path_end(st, r), sh
        wo = to_local(hit, -d)
        m_idx = scene.tri_material[h.face]
        if scene.num_lights > 0:
            u = wp.vec4(wp.randf(rng), wp.randf(rng), wp.randf(rng), wp.randf(rng))
            sh = nee_mesh(scene, hit, m_idx, wo, thr, bounce + 1, u)
            r.rays += sh.active
        bn = preview_bounce(scene.materials[m_idx], wo, hit.t, hit.b, hit.ns, hit.ng, wp.randf(rng), wp.randf(rng), wp.randf(rng))
        if bn.pdf <= 0.0:
            return path_end(st, r), sh
        thr = wp.cw_mul(thr, bn.weight)
        pdf_prev = bn.pdf
        o = spawn_origin(hit)
        d = bn.wi
    else:
        if bounce == prm.max_depth:
            return path_end(st, r), sh
        frame = hair_frame(ch.tangent, -d)
        wo = frame * (-d)
        b = hair_bsdf_setup(hair.materials[ch.prim], ch.h)
        if scene.num_lights > 0:
            u = wp.vec4(wp.randf(rng), wp.randf(rng), wp.randf(rng), wp.randf(rng))
            sh = nee_hair(scene, hair, ch, b, frame, wo, thr, bounce + 1, u)
            r.rays += sh.active
        hs = hair_bsdf_sample(b, wo, wp.randf(rng), wp.vec2(wp.randf(rng), wp.randf(rng)))
        if hs.pdf <= 0.0:
            return path_end(st, r), sh
        thr = wp.cw_mul(thr, hs.f) / hs.pdf
        pdf_prev = hs.pdf
        o = ch.axis
        d = wp.normalize(wp.transpose(frame) * hs.wi)
        seg = ch.seg
        ignore_t = 2.0 * ch.radius
    if bounce + 1 >= prm.rr_start:
        survive = wp.min(wp.max(wp.max(thr[0], thr[1]), thr[2]), 1.0)
        if wp.randf(rng) >= survive:
            r.depth = bounce + 1
            r.rr_killed = 1
            return path_end(st, r), sh
        thr = thr / survive
    out = st
    out.o = o
    out.d = d
    out.thr = thr
    out.pdf_prev = pdf_prev
    out.seg = seg
    out.ignore_t = ignore_t
    out.rng = rng
    out.r = r
    out.bounce = bounce + 1
    out.done = wp.where(bounce + 1 > prm.max_depth, 1, 0)
    return out, sh


@wp.func
def shadow_blocked(scene: SceneData, hair: HairData, sh: ShadowRay) -> bool:
    return occluded(scene, hair, sh.o, sh.d, sh.dist, sh.seg, sh.ignore_t)


@wp.func
def shadow_resolve(scene: SceneData, hair: HairData, prm: PathParams, r: PathResult, sh: ShadowRay) -> PathResult:
    """Add the next-event estimate where its shadow ray reaches the light."""
    if sh.active != 0:
        if not shadow_blocked(scene, hair, sh):
            return add_at_depth(r, sh.L, sh.depth, prm.beta)
    return r


@wp.func
def path_step(scene: SceneData, hair: HairData, prm: PathParams, st: PathState) -> PathState:
    """Trace the path's next ray and scatter at its hit (one vertex), its shadow ray included.
    The wavefront tracer runs the same three stages as kernels of their own."""
    out, sh = path_scatter(scene, hair, prm, st, path_intersect(scene, hair, st))
    out.r = shadow_resolve(scene, hair, prm, out.r, sh)
    return out


@wp.func
def trace_path(scene: SceneData, hair: HairData, prm: PathParams, o: wp.vec3, d: wp.vec3, t_far: float,
               rng: wp.uint32) -> PathResult:
    """One camera path to its end (the learned methods' full-path targets)."""
    st = path_begin(o, d, t_far, rng)
    while st.done == 0:
        st = path_step(scene, hair, prm, st)
    return st.r
