"""`--method ltc-shadow`: LTC direct lighting with analytic soft shadows (KT et al. 2021), per
camera hit and light (shade_light); camera_kernel.py holds the camera-ray kernel it shares with
`ltc` (visibility off).

Per camera hit and light above its horizon (shade.light_above):
1. Cull: one BVH query with the box of the point and the light, and the hull test
   (visibility.hull_culls) on each part it returns (visible_light.first_blocker). Parts wholly
   on or below the point's geometric tangent plane cannot block a ray that leaves above it (the
   path tracer drops such rays too), so they do not count. No part left: the `ltc` integrals,
   bit for bit, and no visibility work ("skipped" pairs). The hull test runs on a coarse
   polygon that holds the light (shade.cull_polygon: 8 vertices for disks and spheres). Mesh
   lights, and every light under "rays:N", cull by the bounding sphere's box alone (`reaches`).
2. Otherwise visibility.shadowed_light_integral from the point lifted by its ray offset (as the
   path tracer's shadow rays start), for the light's polygon: analytic lights as in `ltc`,
   convex mesh lights by their silhouette loop, other mesh lights front triangle by triangle.
3. Where it flags (flags != 0), or everywhere with visibility "rays:N": the ratio estimator of
   Heitz et al. 2018, the unshadowed LTC integrals x the visible fraction estimated with shadow
   rays, per lobe (weights cos/pdf for Lambert, GGX x cos/pdf for the specular lobe). It is
   consistent (bias O(1/N)); with no usable sample the fraction is 1.
Fresnel, magnitude and radiance are applied as in `ltc`. Per-pixel counters (C_*) are summed
into the stats: nothing that leaves the analytic path goes uncounted.
"""

from __future__ import annotations

import time

import numpy as np
import warp as wp

from usd_scenes.device import DeviceScene, LightData, MaterialData, SceneData
from .emitters import DISK, MESH, SPHERE, sample_one_light
from .ggx import ggx_eval
from .light_sampling import INF
from .occluders import LOOP_BROKEN, LOOP_EMPTY, LOOP_OK, LOOP_OVERFLOW, STAGE_CULL, OccluderData, PartLoop
from .polygon import CAPACITY, polygon_add, polygon_empty, polygon_triangle
from .shade import cull_polygon, emitting_face, light_polygon, pair_integrals, pair_vector, unshadowed_pair
from .shade_data import LtcData
from .shadow_data import ShadowData
from .silhouette import MeshEdges, silhouette_first, silhouette_next
from .surface import SurfaceHit, spawn_origin, to_local
from .gnomonic import GnomonicFrame, gnomonic_frame
from .visibility import FLAG_LOOP, LightHull, ShadowedIntegral, box_outside, light_hull
from .visible_light import first_blocker, polygon_light_integral, shadowed_light_integral

VIS_NONE, VIS_SHADOWS = 0, 1  # kernel specialisations (wp.static)
# Per-pixel counters, summed over its camera rays and lights.
C_PAIRS, C_SKIPPED, C_ANALYTIC, C_FALLBACK, C_TESTED, C_CULLED, C_OVERLAP, C_PIECES, C_RAYS, C_FLAGS = range(10)
COUNTER_NAMES = ("pairs", "skipped_no_occluder", "analytic", "fallback", "parts_tested", "parts_culled",
                 "parts_overlapping", "pieces", "shadow_rays", "flags_or")
Counters = wp.types.vector(length=10, dtype=wp.int32)


@wp.struct
class LightShade:
    e: wp.vec2  # (form factor, LTC integral) of the visible light
    f: wp.vec3  # the unshadowed light's specular form-factor vector (ltc_ratio's), 0 unless spec
    c: Counters


@wp.func
def reaches(occ: OccluderData, x: wp.vec3, ng: wp.vec3, eps: float, b: wp.vec4) -> bool:
    """Some part's box meets the box of x and the light's bounding sphere, above x's plane."""
    r = wp.vec3(b[3])
    c = wp.vec3(b[0], b[1], b[2])
    query = wp.bvh_query_aabb(occ.bvh, wp.min(x, c - r), wp.max(x, c + r))
    part = int(0)
    while wp.bvh_query_next(query, part):
        if part < occ.num_parts and not box_outside(occ.lower[part], occ.upper[part], x, ng, eps):
            return True
    return False


@wp.func
def mesh_loop(m: MeshEdges, x: wp.vec3) -> PartLoop:
    """A convex mesh light's silhouette as a Polygon, with a status rather than a cut loop."""
    r = PartLoop()
    r.poly = polygon_empty()
    r.status = LOOP_EMPTY
    v0 = silhouette_first(m, x)
    if v0 < 0:
        return r
    v = v0
    for i in range(m.edge_verts.shape[0]):
        if r.poly.n == CAPACITY:
            r.status = LOOP_OVERFLOW
            return r
        r.poly = polygon_add(r.poly, m.points[v] - x)
        v = silhouette_next(m, v, x)
        if v == v0:
            r.status = LOOP_OK
            return r
        if v < 0:
            break
    r.status = LOOP_BROKEN
    return r


@wp.func
def add_integral(a: ShadowedIntegral, b: ShadowedIntegral) -> ShadowedIntegral:
    s = a
    s.e = a.e + b.e
    s.flags = a.flags | b.flags
    s.tested = a.tested + b.tested
    s.culled = a.culled + b.culled
    s.overlapping = a.overlapping + b.overlapping
    s.pieces = a.pieces + b.pieces
    return s


@wp.func
def light_visible(occ: OccluderData, ltc: LtcData, li: int, light: LightData, x: wp.vec3, R: wp.mat33,
                  minv: wp.mat33, spec: bool) -> ShadowedIntegral:
    """shadowed_light_integral for any light kind, seen from x."""
    if light.kind != MESH:
        return shadowed_light_integral(occ, x, R, minv, light_polygon(light, light.center - x), spec)
    ml = ltc.mesh_lights[ltc.mesh_slot[li]]
    m = ml.edges
    if ml.convex != 0:
        loop = mesh_loop(m, x)
        if loop.status == LOOP_OK:
            return shadowed_light_integral(occ, x, R, minv, loop.poly, spec)
        s = shadowed_light_integral(occ, x, R, minv, polygon_empty(), spec)  # all zero
        if loop.status != LOOP_EMPTY:
            s.flags = FLAG_LOOP
        return s
    s = shadowed_light_integral(occ, x, R, minv, polygon_empty(), spec)
    for f in range(m.triangles.shape[0]):
        e = emitting_face(ml, f, x)
        if e.emits:
            s = add_integral(s, shadowed_light_integral(occ, x, R, minv, polygon_triangle(e.a, e.b, e.c), spec))
    return s


@wp.func
def ray_ratio(scene: SceneData, li: int, hit: SurfaceHit, wo: wp.vec3, m: MaterialData, spec: bool, n: int,
              seed: int, key: int) -> wp.vec3:
    """(Lambert ratio, specular ratio, rays traced): the visible fraction of each lobe's
    light integral from n light samples and shadow rays, as the path tracer traces them."""
    rng = wp.rand_init(seed, key)
    num = wp.vec2(0.0)
    den = wp.vec2(0.0)
    o = spawn_origin(hit)
    rays = int(0)
    for j in range(n):
        ls = sample_one_light(scene, li, hit.p, wp.randf(rng), wp.randf(rng), wp.randf(rng))
        if ls.pdf <= 0.0 or wp.dot(ls.wi, hit.ng) <= 0.0:
            continue
        wi = to_local(hit, ls.wi)
        if wi[2] <= 0.0:
            continue
        w = wp.vec2(wi[2] / ls.pdf, 0.0)
        if spec:
            w[1] = ggx_eval(wo, wi, m.alpha_x, m.alpha_y) * wi[2] / ls.pdf
        t_max = wp.where(ls.dist >= INF, INF, (ls.dist - wp.dot(o - hit.p, ls.wi)) * (1.0 - 1.0e-4))
        rays += 1
        den += w
        if not wp.mesh_query_ray_anyhit(scene.mesh, o, ls.wi, t_max):
            num += w
    return wp.vec3(wp.where(den[0] > 0.0, num[0] / den[0], 1.0), wp.where(den[1] > 0.0, num[1] / den[1], 1.0),
                   float(rays))


@wp.func
def with_unshadowed(out: LightShade, e: wp.vec4) -> LightShade:
    """out with the unshadowed_pair result e as its integrals and specular vector."""
    r = out
    r.e = pair_integrals(e)
    r.f = pair_vector(e)
    return r


@wp.func
def shade_light(scene: SceneData, ltc: LtcData, shd: ShadowData, li: int, hit: SurfaceHit, R: wp.mat33,
                minv: wp.mat33, m: MaterialData, wo: wp.vec3, spec: bool, ratio: bool, key: int) -> LightShade:
    """Visible (form factor, LTC integral) of light li at the hit: steps 1-3 of the module doc;
    ratio (a compile-time constant): out.f is wanted, for ltc_ratio."""
    out = LightShade()
    out.c = Counters()
    out.c[C_PAIRS] = 1
    light = scene.lights[li]
    occ = shd.sets[shd.light_set[li]]
    x = spawn_origin(hit)
    poly = polygon_empty()
    f = GnomonicFrame()
    h = LightHull()
    lead = int(-1)  # >= 0: step 1 ran here, in one query; parts it culled before its first survivor
    # Ray-ratio visibility ("rays:N") skips by the bounding sphere's box alone: the hull test
    # costs more than it saves there (H100, 1080p frame: rays:4 9.3 ms with it off, 40 ms on).
    if light.kind != MESH and shd.rays == 0:
        if shd.cull != 0:
            # Step 1 needs only the coarse polygon (and its frame, which holds the light too);
            # the light's own polygon is built for the pairs that go on.
            cp = cull_polygon(light, light.center - x)
            if cp.n >= 3:
                f = gnomonic_frame(cp)
                h = light_hull(x, cp, f)
                first = first_blocker(occ, x, hit.ng, hit.eps, f, h)
                out.c[C_TESTED] = first[1]
                out.c[C_CULLED] = first[2]
                lead = first[0]
            if lead < 0:
                out.c[C_SKIPPED] = 1
                return with_unshadowed(out, unshadowed_pair(ltc, li, light, R, minv, hit.p, spec))
            if light.kind == DISK or light.kind == SPHERE:
                poly = light_polygon(light, light.center - x)
            else:
                poly = cp
        # (no culling: light_visible below builds the polygon and runs step 1 itself)
    elif shd.cull != 0 and not reaches(occ, x, hit.ng, hit.eps, ltc.bound[li]):
        out.c[C_SKIPPED] = 1
        return with_unshadowed(out, unshadowed_pair(ltc, li, light, R, minv, hit.p, spec))
    if occ.stages == STAGE_CULL:  # timing step 1 alone
        out.c[C_ANALYTIC] = 1
        return with_unshadowed(out, unshadowed_pair(ltc, li, light, R, minv, hit.p, spec))
    n_rays = shd.rays
    if n_rays == 0:
        s = ShadowedIntegral()
        if lead >= 0:
            s = polygon_light_integral(occ, x, R, minv, poly, spec, f, h, lead)
        else:
            s = light_visible(occ, ltc, li, light, x, R, minv, spec)
        out.c[C_TESTED] = s.tested
        out.c[C_CULLED] = s.culled
        out.c[C_OVERLAP] = s.overlapping
        out.c[C_PIECES] = s.pieces
        if s.flags == 0:
            out.c[C_ANALYTIC] = 1
            out.e = s.e
            if spec and ratio:  # the correction's points are the whole light's
                out.f = pair_vector(unshadowed_pair(ltc, li, light, R, minv, hit.p, spec))
            return out
        out.c[C_FALLBACK] = 1
        out.c[C_FLAGS] = s.flags
        n_rays = shd.fallback_rays
    # The unshadowed integrals only where they are used: the analytic path has its own, at x.
    e0 = unshadowed_pair(ltc, li, light, R, minv, hit.p, spec)
    r = ray_ratio(scene, li, hit, wo, m, spec, n_rays, shd.seed, key)
    out.e = wp.vec2(e0[0] * r[0], e0[3] * r[1])
    out.f = pair_vector(e0)
    out.c[C_RAYS] = int(r[2])
    return out


# --- host ------------------------------------------------------------------------------------


def parse_visibility(value) -> int:
    """RenderOptions.extra["visibility"]: "analytic" -> 0, "rays:N" -> N (N >= 1)."""
    v = str(value or "analytic")
    if v == "analytic":
        return 0
    if v.startswith("rays:") and v[5:].isdigit() and int(v[5:]) >= 1:
        return int(v[5:])
    raise ValueError(f"--visibility must be 'analytic' or 'rays:N' with N >= 1, got {v!r}")


def parse_max_loop_edges(value) -> int:
    """RenderOptions.extra["max_loop_edges"]: 0 (exact silhouettes of any length) or N >= 3."""
    try:
        n = int(value)
    except (TypeError, ValueError):
        n = -1
    if n != 0 and n < 3:
        raise ValueError(f"--max-loop-edges must be 0 (no limit) or an integer >= 3, got {value!r}")
    return n


def summarise(counts: np.ndarray) -> dict:
    """Counter totals, plus the pixels where some pair took the shadow-ray fallback."""
    tot = counts.reshape(-1, counts.shape[-1]).astype(np.int64).sum(0)
    s = {name: int(tot[i]) for i, name in enumerate(COUNTER_NAMES) if name != "flags_or"}
    s["flags_or"] = int(np.bitwise_or.reduce(counts[..., C_FLAGS].ravel())) if counts.size else 0
    s["fallback_pixels"] = int(np.count_nonzero(counts[..., C_FALLBACK]))
    return s


def render_scene(scene, dscene: DeviceScene, opts) -> tuple[np.ndarray, dict]:
    """The registered `ltc-shadow` method. opts.extra: visibility ("analytic" | "rays:N"),
    fallback_rays (default 64), cull (default True; False: no BVH and no per-light skip),
    decompose (default True; False: per-triangle occluder parts), max_loop_edges (default 0;
    N: occluder silhouettes longer than N edges take the fallback, trading exactness for time),
    edge_refine (camera_kernel; default 4, 1 = off), edge_neighbours (default False; True: at one
    camera ray per pixel, edges are found against the neighbouring pixels' rays), edge_msaa
    (default False; True: edge pixels multisampled, camera_kernel.msaa_kernel), ltc_ratio
    (default True: the specular ratio correction, warp_ltc.ltc_ratio)."""
    from usd_scenes.render import image_size
    from . import shade, shade_data, shadow_data
    from .camera_kernel import shading_kernel
    from .camera_launch import launch_shading, parse_edge_msaa, parse_edge_refine, refined_rays

    rays = parse_visibility(opts.extra.get("visibility"))
    refine = parse_edge_refine(opts.extra.get("edge_refine"))
    stages, skipped = {}, {}
    t = time.perf_counter()
    tabs = shade.load_tables(dscene.device, dscene.has_aniso, scene.source)
    stages["ltc_tables"] = time.perf_counter() - t
    t = time.perf_counter()
    tri = bool(opts.extra.get("mesh_triangles", False))
    ltc = dscene.cached(("ltc_light_data", tri), lambda: shade_data.build(scene, dscene, force_triangles=tri))
    ltc.data.ratio = shade_data.parse_ltc_ratio(opts.extra.get("ltc_ratio", True))
    stages["ltc_light_data"] = time.perf_counter() - t
    t = time.perf_counter()
    cfg = (rays, int(opts.extra.get("fallback_rays", 64)), bool(opts.extra.get("cull", True)),
           bool(opts.extra.get("decompose", True)), parse_max_loop_edges(opts.extra.get("max_loop_edges", 0)))
    shd = dscene.cached(("occluders", *cfg), lambda: shadow_data.build(
        scene, dscene.device, rays=cfg[0], fallback_rays=cfg[1], cull=cfg[2], decompose=cfg[3],
        max_loop_edges=cfg[4]))
    shd = shadow_data.with_seed(shd, opts.seed)
    stages["occluders"] = time.perf_counter() - t
    t = time.perf_counter()
    wp.load_module(shading_kernel(dscene.has_aniso, VIS_SHADOWS, bool(ltc.data.ratio)).module, device=dscene.device)
    stages["compile"] = time.perf_counter() - t
    w, h = image_size(scene, opts)
    k = shade.samples_grid(opts.spp)
    nb, msaa = bool(opts.extra.get("edge_neighbours", False)), parse_edge_msaa(opts.extra.get("edge_msaa"))
    img, counts, seconds, edges = launch_shading(dscene, ltc, shd, tabs, scene.camera, w, h, k, dscene.has_aniso,
                                                 VIS_SHADOWS, refine, nb, msaa)
    stages["shade_visibility"] = seconds
    c = summarise(counts)
    if shd.stats["occluder_parts"] == 0:
        skipped["visibility"] = "no occluders in the scene"
    elif c["skipped_no_occluder"]:
        skipped["visibility"] = f"{c['skipped_no_occluder']} of {c['pairs']} point-light pairs: no occluder reaches the light"
    if not dscene.has_aniso:
        skipped["aniso_table"] = "every material is isotropic"
    if dscene.data.dome >= 0:
        import warnings

        skipped["dome_lighting"] = "LTC integrates polygonal lights; the dome is seen by the camera but lights nothing"
        warnings.warn(f"{scene.source}: --method ltc-shadow does not light surfaces with the DomeLight; use pt",
                      stacklevel=2)
    if not scene.curves:
        skipped["hair"] = "no curves in the scene"
    stats = {"seconds": seconds, "camera_rays": refined_rays(w, h, k, refine, edges, nb), "edge_refine": refine,
             "edge_pixels": edges, "edge_neighbours": nb, "edge_msaa": msaa, "ltc_ratio": bool(ltc.data.ratio), "visibility": "analytic" if rays == 0 else f"rays:{rays}",
             "aniso_kernel": dscene.has_aniso, **ltc.stats, **shd.stats, **c, "stages": stages, "skipped": skipped,
             "_counts": counts}
    return img, stats
