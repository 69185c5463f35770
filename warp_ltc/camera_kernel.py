"""The camera-ray kernel of `ltc` and `ltc-shadow`: per pixel a k x k grid of camera rays, each
shaded by the LTC integrals (shade.shade_hit) or, with visibility, light by light through
shadow.shade_light.

Edge refinement. The light integrals are exact per camera ray, so what is left of a pixel's
error is its footprint: where the grid straddles a geometric edge (two surfaces, a crease, a
silhouette against the background, an emitter's outline), k x k rays estimate the covered
fractions coarsely. Such pixels (same_surface fails between two of their rays) are shaded
again with a finer grid (refine k a side, at most FINE_GRID_MAX), which replaces the coarse
value. That is a second pass over the compacted edge pixels, one thread per row of a pixel's
fine grid: refined in the first pass, one edge pixel would hold its whole warp. The fine rays
follow the R2 low-discrepancy sequence (below). The pixels around an emitter's outline are
refined too. Shadow and highlight boundaries are not edges: the integrals already resolve
them within every ray. The edge passes and the host launch are in camera_launch.py.
"""

from __future__ import annotations

import warp as wp

from usd_scenes.device import SceneData
from .camera import CameraData, camera_ray_dir, tile_pixel
from .material import has_specular
from .shade import camera_emission, light_above, light_colour, lobe_matrix, ratio_specular, shade_hit, specular_scale
from .shade_data import LtcData
from .shadow import C_FLAGS, VIS_NONE, VIS_SHADOWS, Counters, shade_light
from .shadow_data import ShadowData
from .surface import surface_hit, to_local
from .tables import AnisoTable, IsoTable, LtcLobe
from . import occupancy, tables

__all__ = ["VIS_NONE", "VIS_SHADOWS", "shading_kernel"]

EDGE_COS = 0.9  # rays whose geometric normals differ by more (about 26 degrees) see a crease
EDGE_PLANE = 1.0e-3  # a hit this far (x its distance) off the other's plane is another surface


@wp.struct
class EdgeKey:
    """What a camera ray hit, as same_surface compares it; kept per pixel where one ray per
    pixel is compared with its neighbours' (launch_shading, neighbours=True)."""

    hit: wp.int32
    material: wp.int32
    emits: wp.int32  # the ray sees an emitter directly
    p: wp.vec3
    n: wp.vec3  # geometric normal
    t: float


@wp.struct
class CameraRay:
    """A traced camera ray: what it hit (key), what it sees of the emitters, and the query."""

    key: EdgeKey
    L_emit: wp.vec3
    o: wp.vec3
    d: wp.vec3
    face: wp.int32
    u: float
    v: float


@wp.struct
class CameraSample:
    """One camera ray's radiance, its visibility counters, and what it hit."""

    L: wp.vec3
    c: Counters
    key: EdgeKey


@wp.func
def same_surface(a: EdgeKey, b: EdgeKey) -> bool:
    if a.hit != b.hit or a.emits != b.emits:
        return False
    if a.hit == 0:
        return True
    if a.material != b.material or wp.dot(a.n, b.n) < EDGE_COS:
        return False
    return wp.abs(wp.dot(a.n, b.p - a.p)) <= EDGE_PLANE * wp.max(a.t, b.t)


PASS_COARSE, PASS_FINE = 0, 1
MSAA_CLUSTERS = 4  # surfaces an edge pixel's rays may see before the rest are shaded ray by ray
# Rays (R2 points) that measure an emitter's outline in a multisampled pixel: its coverage is the
# only error there and the light's radiance multiplies it (default.usda at 512 x 512, 16 x 16 rays:
# the SphereLight's outline alone was 3.8e-5 of the image MSE, against 8.5e-5 in all on an H200).
EMIT_RAYS = 4096
EDGE_SURFACE, EDGE_EMITTER = 1, 2  # coarse-pass flags: an edge between surfaces, an emitter's outline


@wp.func
def edge_between(edge: int, a: EdgeKey, b: EdgeKey) -> int:
    """The edge flag so far, updated for rays a and b: an emitter's outline wins over a surface edge."""
    if a.emits != b.emits:
        return EDGE_EMITTER
    if edge == 0 and not same_surface(a, b):
        return EDGE_SURFACE
    return edge
FINE_GRID_MAX = 32  # edge pixels get at most a 32 x 32 grid
# The fine grid's rays sit on Roberts' R2 sequence, not on a regular grid: its points have
# distinct x and y, so an edge along a pixel axis (a box's side) is resolved to 1/n of the
# pixel, not 1/kr (shadow_box, 64 x 64: 64 R2 rays leave the error of 256 grid rays x 2.3).
R2_A1, R2_A2 = 0.7548776662466927, 0.5698402909980532  # 1/g, 1/g^2, g the plastic number


@wp.func
def fine_offset(i: int) -> wp.vec2:
    """The i-th fine ray's offset in its pixel: Roberts' R2 sequence."""
    return wp.vec2(wp.frac(0.5 + float(i) * R2_A1), wp.frac(0.5 + float(i) * R2_A2))


@wp.func
def surface_key(k: EdgeKey) -> EdgeKey:
    """k as multisampling groups rays: the surface behind a light is one surface whether the
    light covers it there or not (each ray's emission is added on its own)."""
    s = k
    s.emits = 0
    return s


@wp.func
def slot_of(slots: wp.array[EdgeKey], s0: int, nc: int, k: EdgeKey) -> int:
    """The first of slots[s0 : s0 + nc] on k's surface, or -1."""
    c = int(-1)
    for j in range(nc):
        if c < 0 and same_surface(slots[s0 + j], k):
            c = j
    return c


@wp.func
def add_counts(a: Counters, b: Counters) -> Counters:
    s = a + b
    s[C_FLAGS] = a[C_FLAGS] | b[C_FLAGS]  # flags are or-ed, the rest summed
    return s


_FUNCS: dict[tuple, tuple] = {}
_KERNELS: dict[tuple, wp.Kernel] = {}


def camera_funcs(aniso: bool, visibility: int, ratio: bool = True) -> tuple:
    """(camera_trace, camera_shade, camera_sample) for this table, visibility and ltc_ratio
    choice (ratio=False compiles none of the correction: the plain LTC's kernel is smaller and
    spills less); each kernel calls camera_shade from one place only (its code is large: a
    second call site would double the kernel's size and compile time)."""
    key = (bool(aniso), int(visibility), bool(ratio))
    if key in _FUNCS:
        return _FUNCS[key]
    ANISO, VIS, RATIO = key

    @wp.func
    def camera_trace(scene: SceneData, cam: CameraData, width: int, height: int, x: float, y: float) -> CameraRay:
        cr = CameraRay()
        d = camera_ray_dir(cam, x, y, width, height)
        cos_f = wp.dot(d, cam.forward)
        cr.o = cam.origin + (cam.near / cos_f) * d
        cr.d = d
        q = wp.mesh_query_ray(scene.mesh, cr.o, d, (cam.far - cam.near) / cos_f)
        cr.L_emit = camera_emission(scene, cr.o, d, q.result, q.t, q.face, q.normal)
        cr.key.emits = wp.where(cr.L_emit[0] + cr.L_emit[1] + cr.L_emit[2] > 0.0, 1, 0)
        if q.result:
            cr.key.hit = 1
            cr.key.t = q.t
            cr.key.n = q.normal
            cr.key.material = scene.tri_material[q.face]
            cr.key.p = cr.o + q.t * d
            cr.face = q.face
            cr.u = q.u
            cr.v = q.v
        return cr

    @wp.func
    def camera_shade(scene: SceneData, ltc: LtcData, shd: ShadowData, iso: IsoTable, atab: AnisoTable,
                     cr: CameraRay, key: int) -> CameraSample:
        """The light a traced camera ray's surface reflects (cs.L; its emission not included)."""
        cs = CameraSample()
        cs.key = cr.key
        if cr.key.hit == 0:
            return cs
        hit = surface_hit(scene, cr.o, cr.d, cr.key.t, cr.face, cr.u, cr.v, cr.key.n)
        wo = to_local(hit, -cr.d)
        if wo[2] <= 0.0:
            return cs  # viewed from below its shading hemisphere: the BSDF is zero
        m = scene.materials[cr.key.material]
        spec = has_specular(m)
        lobe = LtcLobe()
        if spec:
            if wp.static(ANISO):
                if wp.abs(m.alpha_x - m.alpha_y) > 1.0e-6 * wp.max(m.alpha_x, m.alpha_y):
                    lobe = tables.ltc_aniso_lookup(atab, wo, m.alpha_x, m.alpha_y)
                else:
                    lobe = tables.ltc_iso_lookup(iso, wo, m.alpha_x)
            else:
                lobe = tables.ltc_iso_lookup(iso, wo, m.alpha_x)
        if wp.static(VIS == VIS_NONE):
            cs.L = shade_hit(scene, ltc, hit, m, lobe, wo, spec, wp.static(RATIO))
        else:
            R = wp.matrix_from_rows(hit.t, hit.b, hit.ns)  # world -> shading frame
            minv = lobe.minv * R
            f_spec = specular_scale(m, lobe)
            M = lobe_matrix(lobe, spec and wp.static(RATIO))
            out = wp.vec3(0.0)  # summed as shade_hit sums, so unoccluded pixels equal `ltc`'s
            for li in range(scene.num_lights):
                light = scene.lights[li]
                if light_above(light, ltc.bound[li], hit):
                    r = shade_light(scene, ltc, shd, li, hit, R, minv, m, wo, spec, wp.static(RATIO),
                                    key * scene.num_lights + li)
                    out += light_colour(light, m, ratio_specular(m, M, wo, f_spec, r.f, spec and wp.static(RATIO)), r.e,
                                        spec)
                    fl = cs.c[C_FLAGS] | r.c[C_FLAGS]
                    cs.c += r.c
                    cs.c[C_FLAGS] = fl  # flags are or-ed, the rest summed
            cs.L = out
        return cs

    @wp.func
    def camera_sample(scene: SceneData, ltc: LtcData, shd: ShadowData, cam: CameraData, iso: IsoTable,
                      atab: AnisoTable, width: int, height: int, x: float, y: float, key: int) -> CameraSample:
        cr = camera_trace(scene, cam, width, height, x, y)
        cs = camera_shade(scene, ltc, shd, iso, atab, cr, key)
        cs.L += cr.L_emit
        return cs

    _FUNCS[key] = (camera_trace, camera_shade, camera_sample)
    return _FUNCS[key]


def _kernel_key(kind: str, aniso: bool, visibility: int, ratio: bool) -> tuple[tuple, dict]:
    """The kernel cache's key, and the launch options (register caps) it includes."""
    opts = occupancy.kernel_options("ltc" if visibility == VIS_NONE else "ltc_shadow")
    frozen = tuple(sorted((k, tuple(sorted(v.items())) if isinstance(v, dict) else v) for k, v in opts.items()))
    return (kind, bool(aniso), int(visibility), bool(ratio), frozen), opts  # module_options is a dict


def shading_kernel(aniso: bool, visibility: int, ratio: bool = True) -> wp.Kernel:
    """aniso=False compiles no anisotropic lookup; VIS_NONE compiles no visibility at all
    (`ltc`), VIS_SHADOWS the shadowed path of shadow.shade_light; ratio=False no ltc_ratio."""
    key, opts = _kernel_key("shading", aniso, visibility, ratio)
    if key in _KERNELS:
        return _KERNELS[key]
    VIS = key[2]
    camera_trace, camera_shade, camera_sample = camera_funcs(aniso, visibility, ratio)

    @wp.kernel(module="unique", enable_backward=False, **opts)
    def shading(scene: SceneData, ltc: LtcData, shd: ShadowData, cam: CameraData, iso: IsoTable, atab: AnisoTable,
                width: int, height: int, k: int, kr: int, mode: int, edges: wp.array[wp.int32],
                img: wp.array[wp.vec3], counts: wp.array[Counters], flags: wp.array[wp.int32],
                rows: wp.array[wp.vec3], row_counts: wp.array[Counters], keys: wp.array[EdgeKey]):
        """mode PASS_COARSE: thread -> pixel, its k x k grid, and flags[pix] = 1 on an edge (or,
        with one ray per pixel, keys[pix] for neighbour_edges); mode PASS_FINE: thread ->
        (edge pixel e, row) of its kr x kr fine rays, row sums in rows."""
        tid = wp.tid()
        pix = int(0)
        g = k
        i0 = int(0)
        n = k * k
        if mode == PASS_COARSE:
            pix = tile_pixel(tid, width, height)
            if pix < 0:
                return
        else:
            pix = edges[tid // kr]
            g = kr
            i0 = (tid % kr) * kr
            n = kr
        px = float(pix % width)
        py = float(pix // width)
        base = wp.where(mode == PASS_COARSE, pix * k * k, width * height * k * k + pix * kr * kr)  # shadow-ray keys
        acc = wp.vec3(0.0)
        cnt = Counters()
        first = EdgeKey()
        edge = int(0)
        for j in range(n):
            i = i0 + j
            sx = (float(i % g) + 0.5) / float(g)
            sy = (float(i // g) + 0.5) / float(g)
            if mode == PASS_FINE:
                f = fine_offset(i)
                sx = f[0]
                sy = f[1]
            cs = camera_sample(scene, ltc, shd, cam, iso, atab, width, height, px + sx, py + sy, base + i)
            acc += cs.L
            cnt = add_counts(cnt, cs.c)
            if mode == PASS_COARSE and kr > k:  # kr == k: no fine grid, nothing to flag
                if j == 0:
                    first = cs.key
                else:
                    edge = edge_between(edge, first, cs.key)
        if mode == PASS_COARSE:
            img[pix] = acc / float(n)
            if kr > k:
                keys[pix] = first  # neighbour_edges compares it with the neighbours'
            if kr > k and k > 1:
                flags[pix] = edge
            if wp.static(VIS != VIS_NONE):
                counts[pix] = cnt
        else:
            rows[tid] = acc
            if wp.static(VIS != VIS_NONE):
                row_counts[tid] = cnt

    _KERNELS[key] = shading
    return shading


def msaa_kernel(aniso: bool, visibility: int, ratio: bool = True) -> wp.Kernel:
    """The edge pixels by multisampling, one thread a pixel (camera_launch, msaa): its kr x kr
    fine rays give each surface's coverage and every ray's emission (EMIT_RAYS of them where an
    emitter's outline crosses the pixel); each surface (the first
    ns <= MSAA_CLUSTERS; slots holds their keys, ns a pixel) is shaded once per pixel quadrant
    it covers, at its rays' centroid there, weighted by their count. The light integrals vary
    smoothly over a piece of one surface, the coverage does not: that is where the rays go.
    Quadrants keep a soft shadow's curvature across a large pixel (one point a surface: 5x
    the error at 20 x 20 pixels on shadow_box). Rays on further surfaces are shaded one by one."""
    key, opts = _kernel_key("msaa", aniso, visibility, ratio)
    if key in _KERNELS:
        return _KERNELS[key]
    VIS = key[2]
    camera_trace, camera_shade, _ = camera_funcs(aniso, visibility, ratio)

    @wp.kernel(module="unique", enable_backward=False, **opts)
    def msaa_shading(scene: SceneData, ltc: LtcData, shd: ShadowData, cam: CameraData, iso: IsoTable,
                     atab: AnisoTable, width: int, height: int, k: int, kr: int, edges: wp.array[wp.int32],
                     img: wp.array[wp.vec3], counts: wp.array[Counters], slots: wp.array[EdgeKey]):
        tid = wp.tid()
        pix = edges[tid]
        n = kr * kr
        ns = slots.shape[0] // edges.shape[0]
        s0 = tid * ns
        base = width * height * k * k + pix * kr * kr  # shadow-ray keys, as the fine pass's
        px = float(pix % width)
        py = float(pix // width)
        L = wp.vec3(0.0)
        emits = int(0)
        cnt = Counters()
        cn = wp.mat44(0.0)  # [surface, quadrant]: rays, their summed x and y, the first one
        cx = wp.mat44(0.0)
        cy = wp.mat44(0.0)
        first = wp.mat44(0.0)
        nc = int(0)
        spill = int(0)
        for i in range(n):  # coverage
            f = fine_offset(i)
            cr = camera_trace(scene, cam, width, height, px + f[0], py + f[1])
            L += cr.L_emit  # emission per ray: a light's outline is coverage too
            emits += cr.key.emits
            kk = surface_key(cr.key)
            c = slot_of(slots, s0, nc, kk)
            if c < 0 and nc < ns:
                slots[s0 + nc] = kk
                c = nc
                nc += 1
            if c < 0:
                spill = 1
            else:
                q = wp.where(f[0] < 0.5, 0, 1) + wp.where(f[1] < 0.5, 0, 2)
                if cn[c, q] == 0.0:
                    first[c, q] = float(i)
                cn[c, q] = cn[c, q] + 1.0
                cx[c, q] = cx[c, q] + f[0]
                cy[c, q] = cy[c, q] + f[1]
        if emits > 0 and emits < n:  # an emitter's outline: its coverage from EMIT_RAYS rays
            m = wp.max(n, EMIT_RAYS)
            for i in range(n, m):
                f = fine_offset(i)
                L += camera_trace(scene, cam, width, height, px + f[0], py + f[1]).L_emit
            L = L * (float(n) / float(m))
        # Shading, from one call site: the (surface, quadrant) cells, then (if any ray found no
        # slot) every such ray, traced again.
        for j in range(4 * nc + spill * n):
            weight = float(1.0)
            i1 = j - 4 * nc
            ki = i1  # the shadow-ray key: the cell's first ray, or the spilled ray itself
            cr = CameraRay()
            if j < 4 * nc:
                c = j // 4
                q = j % 4
                if slots[s0 + c].hit == 0 or cn[c, q] == 0.0:
                    continue
                weight = cn[c, q]
                i1 = int(first[c, q])
                ki = i1
                cr = camera_trace(scene, cam, width, height, px + cx[c, q] / weight, py + cy[c, q] / weight)
                if same_surface(slots[s0 + c], surface_key(cr.key)):
                    i1 = -1  # the centroid is on this surface: shade there
            if i1 >= 0:  # a spilled ray, or a cell whose centroid fell off its surface: its first ray
                f = fine_offset(i1)
                cr = camera_trace(scene, cam, width, height, px + f[0], py + f[1])
                if j >= 4 * nc and slot_of(slots, s0, nc, surface_key(cr.key)) >= 0:
                    continue  # in a slot: shaded with its cell
            cs = camera_shade(scene, ltc, shd, iso, atab, cr, base + ki)
            L += weight * cs.L
            cnt = add_counts(cnt, cs.c)
        img[pix] = L / float(n)
        if wp.static(VIS != VIS_NONE):
            counts[pix] = add_counts(counts[pix], cnt)

    _KERNELS[key] = msaa_shading
    return msaa_shading


def outline_emission_kernel() -> wp.Kernel:
    """Grid sampling's fine pass at an emitter's outline (multisampling does this inside
    msaa_kernel): for each edge pixel whose kr x kr fine rays see an emitter and something else,
    img += (emission over EMIT_RAYS R2 rays) - (over the kr^2 fine rays, the very rays the fine
    pass shaded, so their emission cancels exactly). It traces, and shades nothing."""
    key = ("outline_emission",)
    if key in _KERNELS:
        return _KERNELS[key]
    camera_trace = camera_funcs(False, VIS_NONE)[0]  # tracing depends on neither choice

    @wp.kernel(module="unique", enable_backward=False)
    def outline_emission(scene: SceneData, cam: CameraData, width: int, height: int, kr: int,
                         edges: wp.array[wp.int32], img: wp.array[wp.vec3]):
        pix = edges[wp.tid()]
        px = float(pix % width)
        py = float(pix // width)
        n = kr * kr
        e = wp.vec3(0.0)
        emits = int(0)
        for i in range(n):
            f = fine_offset(i)
            cr = camera_trace(scene, cam, width, height, px + f[0], py + f[1])
            e += cr.L_emit
            emits += cr.key.emits
        if emits > 0 and emits < n:
            m = wp.max(n, EMIT_RAYS)
            fine = e
            for i in range(n, m):
                f = fine_offset(i)
                fine += camera_trace(scene, cam, width, height, px + f[0], py + f[1]).L_emit
            img[pix] = img[pix] + fine / float(m) - e / float(n)

    _KERNELS[key] = outline_emission
    return outline_emission
