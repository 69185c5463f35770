"""The camera-ray kernel of `ltc` and `ltc-shadow`: per pixel a k x k grid of camera rays, each
shaded by the LTC integrals (shade.shade_hit) or, with visibility, light by light through
shadow.shade_light.

Deferred pairs (visibility). Most (ray, light) pairs are decided by step 1 of shade_light
(no occluder reaches the light, or the hull test culls every part), a cheap test; the rest
need steps 2-5, a long, local-memory-heavy path. Done inline, a warp holding one such pair
runs it while its other lanes wait, and the kernel carries that path's registers and stack
for every pixel. So the camera kernel does step 1 only (shadow.shade_light_culled) and flags
the other pairs; pair_kernel then runs shade_light for the flagged pairs, compacted, one per
thread, tracing their camera rays again, and add_deferred adds each target's results in
ray-then-light order. Per pair the result is shade_light's, bit for bit; the image differs from
an inline sum by float rounding (about 1e-7 relative) as the sum is grouped differently.

Edge refinement. The light integrals are exact per camera ray, so what is left of a pixel's
error is its footprint: where the grid straddles a geometric edge (two surfaces, a crease, a
silhouette against the background, an emitter's outline), k x k rays estimate the covered
fractions coarsely. Such pixels (same_surface fails between two of their rays) are shaded
again with a finer grid (refine k a side, at most FINE_GRID_MAX), which replaces the coarse
value. That is a second pass over the compacted edge pixels, one thread per row of a pixel's
fine grid: refined in the first pass, one edge pixel would hold its whole warp. The pixels
around an emitter's outline are refined too (grow_emitter_edges). Shadow and
highlight boundaries are not edges: the integrals already resolve them within every ray.
"""

from __future__ import annotations

import warp as wp

from usd_scenes.device import MaterialData, SceneData
from .camera import CameraData, camera_ray_dir, tile_pixel
from .material import has_specular
from .shade import camera_emission, light_above, light_colour, shade_hit, specular_scale
from .shade_data import LtcData
from .shadow import C_FLAGS, VIS_NONE, VIS_SHADOWS, Counters, shade_light, shade_light_culled
from .shadow_data import ShadowData
from .surface import SurfaceHit, surface_hit, to_local
from .tables import AnisoTable, IsoTable, LtcLobe
from . import occupancy, tables

__all__ = ["VIS_NONE", "VIS_SHADOWS", "pair_kernel", "shading_kernel"]

EDGE_COS = 0.9  # rays whose geometric normals differ by more (about 26 degrees) see a crease
EDGE_PLANE = 1.0e-3  # a hit this far (x its distance) off the other's plane is another surface


@wp.struct
class CameraSample:
    """One camera ray's radiance, its visibility counters, and what it hit (for same_surface)."""

    L: wp.vec3
    c: Counters
    hit: wp.int32
    material: wp.int32
    emits: wp.int32  # the ray sees an emitter directly
    p: wp.vec3
    n: wp.vec3  # geometric normal
    t: float


@wp.func
def same_surface(a: CameraSample, b: CameraSample) -> bool:
    if a.hit != b.hit or a.emits != b.emits:
        return False
    if a.hit == 0:
        return True
    if a.material != b.material or wp.dot(a.n, b.n) < EDGE_COS:
        return False
    return wp.abs(wp.dot(a.n, b.p - a.p)) <= EDGE_PLANE * wp.max(a.t, b.t)


PASS_COARSE, PASS_FINE = 0, 1
EDGE_SURFACE, EDGE_EMITTER = 1, 2  # coarse-pass flags: an edge between surfaces, an emitter's outline
FINE_GRID_MAX = 32  # edge pixels get at most a 32 x 32 grid


@wp.func
def add_counts(a: Counters, b: Counters) -> Counters:
    s = a + b
    s[C_FLAGS] = a[C_FLAGS] | b[C_FLAGS]  # flags are or-ed, the rest summed
    return s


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


_KERNELS: dict[tuple, wp.Kernel] = {}


@wp.struct
class CameraHit:
    """A camera ray up to its lights: the sample so far (emission), and where lit = 1 the
    hit, wo, material and LTC lobe its lights are shaded with."""

    cs: CameraSample
    lit: wp.int32
    hit: SurfaceHit
    wo: wp.vec3
    m: MaterialData
    spec: wp.int32
    lobe: LtcLobe


def camera_hit_func(aniso: bool):
    """camera_hit, with (aniso) or without the anisotropic lookup compiled in."""
    key = ("camera_hit", bool(aniso))
    if key in _KERNELS:
        return _KERNELS[key]
    ANISO = bool(aniso)

    @wp.func
    def camera_hit(scene: SceneData, cam: CameraData, iso: IsoTable, atab: AnisoTable, width: int, height: int,
                   x: float, y: float) -> CameraHit:
        ch = CameraHit()
        cs = CameraSample()
        d = camera_ray_dir(cam, x, y, width, height)
        cos_f = wp.dot(d, cam.forward)
        o = cam.origin + (cam.near / cos_f) * d
        q = wp.mesh_query_ray(scene.mesh, o, d, (cam.far - cam.near) / cos_f)
        cs.L = camera_emission(scene, o, d, q.result, q.t, q.face, q.normal)
        cs.emits = wp.where(cs.L[0] + cs.L[1] + cs.L[2] > 0.0, 1, 0)
        if q.result:
            cs.hit = 1
            cs.t = q.t
            cs.n = q.normal
            cs.material = scene.tri_material[q.face]
            ch.hit = surface_hit(scene, o, d, q.t, q.face, q.u, q.v, q.normal)
            cs.p = ch.hit.p
            ch.wo = to_local(ch.hit, -d)
            if ch.wo[2] > 0.0:  # else viewed from below its shading hemisphere: the BSDF is zero
                ch.lit = 1
                ch.m = scene.materials[cs.material]
                ch.spec = wp.where(has_specular(ch.m), 1, 0)
                if ch.spec != 0:
                    if wp.static(ANISO):
                        m = ch.m
                        if wp.abs(m.alpha_x - m.alpha_y) > 1.0e-6 * wp.max(m.alpha_x, m.alpha_y):
                            ch.lobe = tables.ltc_aniso_lookup(atab, ch.wo, m.alpha_x, m.alpha_y)
                        else:
                            ch.lobe = tables.ltc_iso_lookup(iso, ch.wo, m.alpha_x)
                    else:
                        ch.lobe = tables.ltc_iso_lookup(iso, ch.wo, ch.m.alpha_x)
        ch.cs = cs
        return ch

    _KERNELS[key] = camera_hit
    return camera_hit


@wp.struct
class RayAt:
    pix: int  # -1: past the image's edge
    x: float  # image-plane position
    y: float
    key: int  # the ray's shadow-ray random stream


@wp.func
def ray_at(mode: int, t: int, j: int, width: int, height: int, k: int, kr: int, edges: wp.array[wp.int32]) -> RayAt:
    """Ray j of target t: in PASS_COARSE of pixel tile_pixel(t)'s k x k grid, in PASS_FINE of
    row t of an edge pixel's kr x kr grid (keys after all the coarse rays')."""
    r = RayAt()
    g = k
    i = j
    if mode == PASS_COARSE:
        r.pix = tile_pixel(t, width, height)
        r.key = r.pix * k * k + j
    else:
        r.pix = edges[t // kr]
        g = kr
        i = (t % kr) * kr + j
        r.key = width * height * k * k + r.pix * kr * kr + i
    r.x = float(r.pix % width) + (float(i % g) + 0.5) / float(g)
    r.y = float(r.pix // width) + (float(i // g) + 0.5) / float(g)
    return r


def shading_kernel(aniso: bool, visibility: int) -> wp.Kernel:
    """The camera-ray kernel. aniso=False compiles no anisotropic lookup; VIS_NONE compiles no
    visibility at all (`ltc`), VIS_SHADOWS the pass that step 1 decides (shadow.shade_light_culled):
    the pairs it cannot decide are flagged in `defer` for pair_kernel."""
    opts = occupancy.kernel_options("ltc")
    key = ("shading", bool(aniso), int(visibility), tuple(sorted(opts.items())))
    if key in _KERNELS:
        return _KERNELS[key]
    VIS = key[2]
    camera_hit = camera_hit_func(aniso)

    @wp.func
    def camera_sample(scene: SceneData, ltc: LtcData, shd: ShadowData, cam: CameraData, iso: IsoTable,
                      atab: AnisoTable, width: int, height: int, x: float, y: float, defer: wp.array[wp.int32],
                      q0: int) -> CameraSample:
        ch = camera_hit(scene, cam, iso, atab, width, height, x, y)
        cs = ch.cs
        if ch.lit == 0:
            return cs
        spec = ch.spec != 0
        if wp.static(VIS == VIS_NONE):
            cs.L += shade_hit(scene, ltc, ch.hit, ch.m, ch.lobe, spec)
        else:
            R = wp.matrix_from_rows(ch.hit.t, ch.hit.b, ch.hit.ns)  # world -> shading frame
            minv = ch.lobe.minv * R
            f_spec = specular_scale(ch.m, ch.lobe)
            out = wp.vec3(0.0)  # summed as shade_hit sums, so unoccluded pixels equal `ltc`'s
            for li in range(scene.num_lights):
                light = scene.lights[li]
                if light_above(light, ltc.bound[li], ch.hit):
                    r = shade_light_culled(scene, ltc, shd, li, ch.hit, R, minv, spec)
                    if r.defer != 0:
                        defer[q0 + li] = 1
                    else:
                        out += light_colour(light, ch.m, f_spec, r.e, spec)
                        cs.c = add_counts(cs.c, r.c)
            cs.L += out
        return cs

    @wp.kernel(module="unique", enable_backward=False, **opts)
    def shading(scene: SceneData, ltc: LtcData, shd: ShadowData, cam: CameraData, iso: IsoTable, atab: AnisoTable,
                width: int, height: int, k: int, kr: int, mode: int, edges: wp.array[wp.int32], t0: int,
                img: wp.array[wp.vec3], counts: wp.array[Counters], flags: wp.array[wp.int32],
                rows: wp.array[wp.vec3], row_counts: wp.array[Counters], defer: wp.array[wp.int32]):
        """Target t = t0 + tid. PASS_COARSE: t -> pixel (tile_pixel), its k x k grid, and
        flags[pix] = 1 on an edge; PASS_FINE: t -> row of an edge pixel's kr x kr grid, row
        sums in rows. defer[(tid * n + j) * lights + li] = 1: ray j's light li is pair_kernel's."""
        tid = wp.tid()
        t = t0 + tid
        n = wp.where(mode == PASS_COARSE, k * k, kr)
        acc = wp.vec3(0.0)
        cnt = Counters()
        first = CameraSample()
        edge = int(0)
        pix = int(0)
        for j in range(n):
            r = ray_at(mode, t, j, width, height, k, kr, edges)
            pix = r.pix
            if pix < 0:
                return
            cs = camera_sample(scene, ltc, shd, cam, iso, atab, width, height, r.x, r.y, defer,
                               (tid * n + j) * scene.num_lights)
            acc += cs.L
            cnt = add_counts(cnt, cs.c)
            if mode == PASS_COARSE and kr > k:  # kr == k: no fine grid, nothing to flag
                if j == 0:
                    first = cs
                elif first.emits != cs.emits:
                    edge = EDGE_EMITTER
                elif edge == 0 and not same_surface(first, cs):
                    edge = EDGE_SURFACE
        if mode == PASS_COARSE:
            img[pix] = acc / float(n)
            if kr > k:
                flags[pix] = edge
            if wp.static(VIS != VIS_NONE):
                counts[pix] = cnt
        else:
            rows[t] = acc
            if wp.static(VIS != VIS_NONE):
                row_counts[t] = cnt

    _KERNELS[key] = shading
    return shading


def pair_kernel(aniso: bool) -> wp.Kernel:
    """The deferred pairs (ltc-shadow's second pass): thread e takes entry q = entries[e] of
    the camera kernel's defer flags, traces that camera ray again (the same ray, bit for bit)
    and runs shadow.shade_light for its light: steps 2-5, the fallback or the shadow rays.
    Compacted, every thread of a warp has this work, where in the camera kernel a few pairs
    that need it would hold their warp (and its local-memory traffic) for all the rest."""
    opts = occupancy.kernel_options("ltc_shadow")
    key = ("pairs", bool(aniso), tuple(sorted(opts.items())))
    if key in _KERNELS:
        return _KERNELS[key]
    camera_hit = camera_hit_func(aniso)

    @wp.kernel(module="unique", enable_backward=False, **opts)
    def pairs(scene: SceneData, ltc: LtcData, shd: ShadowData, cam: CameraData, iso: IsoTable, atab: AnisoTable,
              width: int, height: int, k: int, kr: int, mode: int, edges: wp.array[wp.int32], t0: int, n: int,
              entries: wp.array[wp.int32], vals: wp.array[wp.vec3], cnts: wp.array[Counters]):
        e = wp.tid()
        q = entries[e]
        nl = scene.num_lights
        li = q % nl
        r = ray_at(mode, t0 + q // (n * nl), (q // nl) % n, width, height, k, kr, edges)
        ch = camera_hit(scene, cam, iso, atab, width, height, r.x, r.y)
        spec = ch.spec != 0
        R = wp.matrix_from_rows(ch.hit.t, ch.hit.b, ch.hit.ns)
        s = shade_light(scene, ltc, shd, li, ch.hit, R, ch.lobe.minv * R, ch.m, ch.wo, spec, r.key * nl + li)
        vals[e] = light_colour(scene.lights[li], ch.m, specular_scale(ch.m, ch.lobe), s.e, spec)
        cnts[e] = s.c

    _KERNELS[key] = pairs
    return pairs
