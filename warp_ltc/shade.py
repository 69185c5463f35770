"""`--method ltc`: unshadowed analytic direct lighting (Heitz et al. 2016) of camera hits.

For each light, the diffuse term is albedo x the form factor of the light's polygon (Lambert
is the identity LTC) and the specular term is (F0 magnitude + (1 - F0) fresnel) x the LTC
integral with the table's Minv, exactly the Lambert + Schlick-GGX sum of material.py, times
ltc_ratio's per-light correction (a ratio quadrature of the exact lobe with Fresnel against the
LTC at one point, five for anisotropic lobes, blended in as the light gets small against the lobe); F0 == 0 has no specular
lobe. Lights wholly below the shading horizon (bounding sphere) or behind a
one-sided face are skipped. The kernel is specialised on `aniso` with wp.static, so an
all-isotropic scene never reads the anisotropic table.

Pixels average a k x k grid of camera rays (k = isqrt(spp)): --spp 1 is one ray through each
pixel centre; larger k box-filters the pixel like the path tracer does. Disk and sphere lights
are polygons of DISK_VERTS vertices, cylinders CYL_CHORDS chords per rim arc (error bounds in
light_shapes.py). Camera rays see emitters exactly as the path tracer's first bounce does.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import warp as wp

from usd_scenes.device import DeviceScene, LightData, MaterialData, SceneData
from usd_scenes.scene import LightKind
from .emitters import CYLINDER, DISK, DOME, MESH, RECT, SPHERE, dome_radiance, emission_along_ray
from .light_sampling import INF
from .light_shapes import cylinder_polygon, disk_polygon, rect_polygon, sphere_polygon
from .ltc_ratio import ltc_ratio
from .polygon import (ClippedLoop, ClippedLoopVec, Polygon, clipped_loop_begin, clipped_loop_edge, clipped_loop_end,
                      clipped_loop_vec_begin, clipped_loop_vector, direction, polygon_empty)
from .sampling import basis_from_normal
from .shade_data import LtcData, LtcScene, MeshLight
from .silhouette import MeshEdges, faces_point, silhouette_first, silhouette_next
from .surface import SurfaceHit
from . import shade_data, tables
from .tables import AnisoTable, IsoTable, LtcLobe

DISK_VERTS = wp.constant(24)  # disk / sphere: <= 7.5e-4 of max(FF, 0.01) beyond 0.3 radii of the rim
CULL_VERTS = wp.constant(8)


def _cull_grow(n_fine: int, n: int) -> float:
    """disk_polygon puts n vertices on the ellipse of scale sqrt(step / sin(step)); an n-gon
    holds the fine one where its inscribed ellipse (cos(pi / n) of its scale) holds the
    fine vertices. A little more, for rounding."""
    s = lambda k: math.sqrt((2 * math.pi / k) / math.sin(2 * math.pi / k))  # noqa: E731
    return s(n_fine) / (math.cos(math.pi / n) * s(n)) * (1.0 + 1.0e-5)


CULL_GROW = wp.constant(_cull_grow(DISK_VERTS, CULL_VERTS))
CYL_CHORDS = wp.constant(11)  # cylinder: 2 x 11 + 2 = 24 vertices, 4.6e-4


@wp.func
def light_polygon(light: LightData, c: wp.vec3) -> Polygon:
    """The analytic light's polygon as seen from the shading point, c = centre - point."""
    if light.kind == RECT:
        return rect_polygon(c, light.ax, light.ay, light.two_sided)
    if light.kind == DISK:
        return disk_polygon(c, light.ax * light.radius, light.ay * light.radius, light.two_sided, DISK_VERTS)
    if light.kind == SPHERE:
        return sphere_polygon(c, light.radius, DISK_VERTS, 1.0)
    if light.kind == CYLINDER:
        return cylinder_polygon(c, light.ax * light.half_length, light.radius, CYL_CHORDS)
    return polygon_empty()


@wp.func
def cull_polygon(light: LightData, c: wp.vec3) -> Polygon:
    """A polygon in the light's plane that holds light_polygon(light, c), with fewer vertices
    where that has many (disk, sphere): the hull test's planes (visibility.light_hull)."""
    if light.kind == DISK:
        g = light.radius * CULL_GROW
        return disk_polygon(c, light.ax * g, light.ay * g, light.two_sided, CULL_VERTS)
    if light.kind == SPHERE:
        return sphere_polygon(c, light.radius, CULL_VERTS, CULL_GROW)
    return light_polygon(light, c)


@wp.struct
class LoopPair:
    """The two clipped loops every light integral runs: diffuse through R (the identity LTC
    in the shading frame) and specular through the LTC's M^-1. Vertices are fed once each
    (loop_pair_to); the last and first are kept transformed, so no vertex is transformed twice."""
    d: ClippedLoop
    s: ClippedLoopVec  # also the form-factor vector, for ltc_ratio
    last_d: wp.vec3  # the last vertex through R, and through M^-1
    last_s: wp.vec3
    first_d: wp.vec3  # the first, to close the loop
    first_s: wp.vec3


@wp.func
def loop_pair_begin(R: wp.mat33, minv: wp.mat33, first: wp.vec3, spec: bool) -> LoopPair:
    lp = LoopPair()
    lp.d = clipped_loop_begin()
    lp.s = clipped_loop_vec_begin()
    lp.first_d = direction(R * first)
    lp.last_d = lp.first_d
    if spec:
        lp.first_s = direction(minv * first)
        lp.last_s = lp.first_s
    return lp


@wp.func
def loop_pair_to(lp: LoopPair, R: wp.mat33, minv: wp.mat33, q: wp.vec3, spec: bool) -> LoopPair:
    """Add the edge from the last vertex to q."""
    r = lp
    qd = direction(R * q)
    r.d = clipped_loop_edge(r.d, r.last_d, qd)
    r.last_d = qd
    if spec:
        qs = direction(minv * q)
        r.s = clipped_loop_edge(r.s, r.last_s, qs)
        r.last_s = qs
    return r


@wp.func
def loop_pair_close(lp: LoopPair, spec: bool) -> wp.vec4:
    """Add the edge from the last vertex back to the first: (diffuse integral, specular F), F the
    LTC's form-factor vector (its z the LTC integral; 0 unless spec)."""
    d = clipped_loop_edge(lp.d, lp.last_d, lp.first_d)
    f = wp.vec3(0.0)
    if spec:
        f = clipped_loop_vector(clipped_loop_edge(lp.s, lp.last_s, lp.first_s))
    return wp.vec4(clipped_loop_end(d), f[0], f[1], f[2])


@wp.func
def silhouette_pair(R: wp.mat33, minv: wp.mat33, m: MeshEdges, x: wp.vec3) -> wp.vec4:
    """(diffuse, specular F) of a convex mesh's silhouette loop, walked once."""
    v0 = silhouette_first(m, x)
    if v0 < 0:
        return wp.vec4(0.0)
    lp = loop_pair_begin(R, minv, m.points[v0] - x, True)
    v = v0
    for i in range(m.edge_verts.shape[0]):
        v = silhouette_next(m, v, x)
        if v < 0:
            return wp.vec4(0.0)  # no closed loop: x is on a face plane or inside
        if v == v0:
            break
        lp = loop_pair_to(lp, R, minv, m.points[v] - x, True)
    return loop_pair_close(lp, True)


@wp.func
def triangle_pair(R: wp.mat33, minv: wp.mat33, a: wp.vec3, b: wp.vec3, c: wp.vec3) -> wp.vec4:
    lp = loop_pair_to(loop_pair_to(loop_pair_begin(R, minv, a, True), R, minv, b, True), R, minv, c, True)
    return loop_pair_close(lp, True)


@wp.struct
class EmittingFace:
    emits: wp.bool  # False: the face sends x nothing
    a: wp.vec3  # its corners relative to x, wound so that the face integrates positive
    b: wp.vec3
    c: wp.vec3


@wp.func
def emitting_face(ml: MeshLight, f: int, x: wp.vec3) -> EmittingFace:
    """Face f of a mesh light as seen from x: as wound where it emits towards x, reversed where
    only its back does (a two-sided open mesh), `emits` False where it sends x nothing."""
    m = ml.edges
    t = m.triangles[f]
    r = EmittingFace()
    r.a = m.points[t[0]] - x
    r.b = m.points[t[1]] - x
    r.c = m.points[t[2]] - x
    r.emits = True
    if not faces_point(m, f, x):
        if ml.two_sided != 0 and wp.dot(m.face_normal[f], x) < m.face_offset[f]:
            b = r.b
            r.b = r.c
            r.c = b
        else:
            r.emits = False
    return r


@wp.func
def mesh_light_pair(R: wp.mat33, minv: wp.mat33, ml: MeshLight, x: wp.vec3) -> wp.vec4:
    """Silhouette for convex mesh lights; else every face towards x, plus (two-sided open
    meshes) every face away from x with its winding reversed."""
    m = ml.edges
    if ml.convex != 0:
        return silhouette_pair(R, minv, m, x)
    s = wp.vec4(0.0)  # the faces' integrals and F vectors add
    for f in range(m.triangles.shape[0]):
        e = emitting_face(ml, f, x)
        if e.emits:
            s += triangle_pair(R, minv, e.a, e.b, e.c)
    return s


@wp.func
def light_faces_point(light: LightData, c: wp.vec3) -> bool:
    """False for a one-sided rect or disk seen from behind (or edge-on)."""
    if (light.kind == RECT or light.kind == DISK) and light.two_sided == 0:
        return wp.dot(c, light.n) < 0.0
    return True


@wp.func
def light_above(light: LightData, b: wp.vec4, hit: SurfaceHit) -> bool:
    """False for the dome (no polygon), lights wholly below the horizon (bounding sphere) and
    one-sided lights seen from behind: those get no work at all."""
    if light.kind == DOME or wp.dot(wp.vec3(b[0], b[1], b[2]) - hit.p, hit.ns) < -b[3]:
        return False
    return light_faces_point(light, light.center - hit.p)


@wp.func
def rect_pair(R: wp.mat33, minv: wp.mat33, c: wp.vec3, ex: wp.vec3, ey: wp.vec3, two_sided: int,
              spec: bool) -> wp.vec4:
    """(form factor, LTC integral) of a RectLight, streamed edge by edge through the clipped
    loop: the same vertices and winding as light_shapes.rect_polygon, but no 24-slot polygon
    is built or copied, which is most of the cost of a quad light."""
    front = wp.dot(c, wp.cross(ex, ey))
    if front == 0.0 or (front < 0.0 and two_sided == 0):
        return wp.vec4(0.0)
    if front < 0.0:
        ey = -ey
    # One loop at a time: a quad's four vertices are cheap to rebuild, and one running loop
    # holds half the registers of a LoopPair.
    e = wp.vec4(clipped_loop_end(quad_loop(clipped_loop_begin(), R, c + ex - ey, c - ex - ey, c - ex + ey, c + ex + ey)))
    if spec:
        f = clipped_loop_vector(quad_loop(clipped_loop_vec_begin(), minv, c + ex - ey, c - ex - ey, c - ex + ey, c + ex + ey))
        e = wp.vec4(e[0], f[0], f[1], f[2])
    return e


@wp.func
def quad_loop(acc: Any, M: wp.mat33, a: wp.vec3, b: wp.vec3, c: wp.vec3, d: wp.vec3):
    """Quad a b c d through M fed to the clipped loop acc (edges a-b, b-c, c-d, d-a)."""
    pa = direction(M * a)
    pb = direction(M * b)
    pc = direction(M * c)
    pd = direction(M * d)
    r = clipped_loop_edge(clipped_loop_edge(acc, pa, pb), pb, pc)
    return clipped_loop_edge(clipped_loop_edge(r, pc, pd), pd, pa)


@wp.func
def disk_pair(R: wp.mat33, minv: wp.mat33, c: wp.vec3, ex: wp.vec3, ey: wp.vec3, two_sided: int,
              spec: bool) -> wp.vec4:
    """light_shapes.disk_polygon's DISK_VERTS-gon, streamed through the clipped loop."""
    front = wp.dot(c, wp.cross(ex, ey))
    if front == 0.0 or (front < 0.0 and two_sided == 0):
        return wp.vec4(0.0)
    step = 2.0 * wp.pi / float(DISK_VERTS)
    scale = wp.sqrt(step / wp.sin(step))
    u = ex * scale
    w = ey * scale
    if front > 0.0:
        w = -w
    cs = wp.cos(step)
    sn = wp.sin(step)
    lp = loop_pair_begin(R, minv, c + u, spec)
    for k in range(DISK_VERTS - 1):
        u_next = cs * u + sn * w
        w = cs * w - sn * u
        u = u_next
        lp = loop_pair_to(lp, R, minv, c + u, spec)
    return loop_pair_close(lp, spec)  # on the exact first vertex


@wp.func
def sphere_pair(R: wp.mat33, minv: wp.mat33, c: wp.vec3, radius: float, spec: bool) -> wp.vec4:
    """A SphereLight integrates as the disk of its tangent-cone circle (light_shapes)."""
    d2 = wp.dot(c, c)
    r2 = radius * radius
    if d2 <= r2:
        return wp.vec4(0.0)
    f = basis_from_normal(c / wp.sqrt(d2))
    rho = radius * wp.sqrt((d2 - r2) / d2)
    t1 = wp.vec3(f[0, 0], f[0, 1], f[0, 2]) * rho
    t2 = wp.vec3(f[1, 0], f[1, 1], f[1, 2]) * rho
    return disk_pair(R, minv, c * (1.0 - r2 / d2), t1, t2, 0, spec)


@wp.func
def cylinder_vertex(c: wp.vec3, ax: wp.vec3, e1: wp.vec3, e2: wp.vec3, radius: float, r_in: float, alpha: float,
                    step: float, k: int, idx: int) -> wp.vec3:
    """Vertex idx of light_shapes.cylinder_polygon: rim +ax for idx <= k, then rim -ax back."""
    i = wp.where(idx <= k, idx, 2 * k + 1 - idx)
    phi = alpha - step * float(i)
    r = wp.where(i == 0 or i == k, radius, r_in)
    return c + wp.where(idx <= k, ax, -ax) + r * (wp.cos(phi) * e1 + wp.sin(phi) * e2)


@wp.func
def cylinder_pair(R: wp.mat33, minv: wp.mat33, c: wp.vec3, ax: wp.vec3, radius: float, k: int,
                  spec: bool) -> wp.vec4:
    """light_shapes.cylinder_polygon's 2 k + 2 vertices, streamed through the clipped loop."""
    u = wp.normalize(ax)
    q = -c - wp.dot(-c, u) * u
    rho = wp.length(q)
    if rho <= radius:
        return wp.vec4(0.0)
    e1 = q / rho
    e2 = wp.cross(u, e1)
    alpha = wp.acos(radius / rho)
    step = 2.0 * alpha / float(k)
    r_in = radius * wp.sqrt(step / wp.sin(step))
    lp = loop_pair_begin(R, minv, cylinder_vertex(c, ax, e1, e2, radius, r_in, alpha, step, k, 0), spec)
    for idx in range(1, 2 * k + 2):
        lp = loop_pair_to(lp, R, minv, cylinder_vertex(c, ax, e1, e2, radius, r_in, alpha, step, k, idx), spec)
    return loop_pair_close(lp, spec)


@wp.func
def unshadowed_pair(ltc: LtcData, li: int, light: LightData, R: wp.mat33, minv: wp.mat33, x: wp.vec3,
                    spec: bool) -> wp.vec4:
    """(form factor, specular F) of light li seen from x, without occluders: pair_integrals
    gives (form factor, LTC integral), pair_vector F (0 unless spec)."""
    e = wp.vec4(0.0)
    c = light.center - x
    if light.kind == MESH:
        e = mesh_light_pair(R, minv, ltc.mesh_lights[ltc.mesh_slot[li]], x)
    elif light.kind == RECT:
        e = rect_pair(R, minv, c, light.ax, light.ay, light.two_sided, spec)
    elif light.kind == DISK:
        e = disk_pair(R, minv, c, light.ax * light.radius, light.ay * light.radius, light.two_sided, spec)
    elif light.kind == SPHERE:
        e = sphere_pair(R, minv, c, light.radius, spec)
    elif light.kind == CYLINDER:
        e = cylinder_pair(R, minv, c, light.ax * light.half_length, light.radius, CYL_CHORDS, spec)
    # Light polygons are positively wound: anything below 0 is float rounding.
    return wp.vec4(wp.max(e[0], 0.0), e[1], e[2], wp.max(e[3], 0.0))


@wp.func
def light_colour(light: LightData, m: MaterialData, f_spec: wp.vec3, e: wp.vec2, spec: bool) -> wp.vec3:
    col = m.diffuse * e[0]
    if spec:
        col += f_spec * e[1]
    return wp.cw_mul(light.radiance, col)


@wp.func
def specular_scale(m: MaterialData, lobe: LtcLobe) -> wp.vec3:
    return m.f0 * lobe.magnitude + (wp.vec3(1.0) - m.f0) * lobe.fresnel


@wp.func
def pair_integrals(e: wp.vec4) -> wp.vec2:
    """(form factor, LTC integral) of an unshadowed_pair result."""
    return wp.vec2(e[0], e[3])


@wp.func
def pair_vector(e: wp.vec4) -> wp.vec3:
    """The specular form-factor vector F of an unshadowed_pair result (F.z: the LTC integral)."""
    return wp.vec3(e[1], e[2], e[3])


@wp.func
def lobe_matrix(lobe: LtcLobe, spec: bool) -> wp.mat33:
    """The LTC's M (cosine space -> shading frame), for ltc_ratio; the identity where unused."""
    if spec:
        return wp.inverse(lobe.minv)
    return wp.identity(n=3, dtype=float)


@wp.func
def ratio_specular(m: MaterialData, M: wp.mat33, wo: wp.vec3, f_spec: wp.vec3, f: wp.vec3, on: bool) -> wp.vec3:
    """f_spec times ltc_ratio's per-channel correction for one light of specular vector f
    (f_spec itself unless on)."""
    if not on:
        return f_spec
    return wp.cw_mul(f_spec, ltc_ratio(f, M, wo, m.alpha_x, m.alpha_y, m.f0, f_spec))


@wp.func
def shade_hit(scene: SceneData, ltc: LtcData, hit: SurfaceHit, m: MaterialData, lobe: LtcLobe, wo: wp.vec3,
              spec: bool, ratio: bool) -> wp.vec3:
    """Reflected radiance at a camera hit seen along wo (shading frame), summed over the lights;
    lobe is the LTC for wo. ratio: ltc_ratio's correction, a compile-time constant of the
    kernel (camera_kernel.camera_funcs), so that the plain LTC's kernel holds none of its code."""
    R = wp.matrix_from_rows(hit.t, hit.b, hit.ns)  # world -> shading frame
    minv = lobe.minv * R
    M = lobe_matrix(lobe, spec and ratio)
    f_spec = specular_scale(m, lobe)
    out = wp.vec3(0.0)
    for li in range(scene.num_lights):
        light = scene.lights[li]
        if light_above(light, ltc.bound[li], hit):
            e = unshadowed_pair(ltc, li, light, R, minv, hit.p, spec)
            out += light_colour(light, m, ratio_specular(m, M, wo, f_spec, pair_vector(e), spec and ratio),
                                pair_integrals(e), spec)
    return out


@wp.func
def camera_emission(scene: SceneData, o: wp.vec3, d: wp.vec3, hit: bool, t: float, face: int, n_face: wp.vec3) -> wp.vec3:
    """What the camera ray sees of the emitters, as the path tracer's first bounce counts it."""
    L = emission_along_ray(scene, o, d, wp.where(hit, t, INF), 0.0, 0)
    if not hit:
        if scene.dome >= 0:
            L += dome_radiance(scene, d)
        return L
    li = scene.tri_light[face]
    if li >= 0 and (wp.dot(n_face, d) < 0.0 or scene.lights[li].two_sided != 0):
        L += scene.lights[li].radiance
    return L


def shade_kernel(aniso: bool, ratio: bool = True) -> wp.Kernel:
    """The unshadowed LTC kernel; aniso=False compiles no anisotropic lookup at all, ratio=False
    no ltc_ratio. It is the shared camera-ray kernel of shadow.py with visibility off."""
    from .camera_kernel import VIS_NONE, shading_kernel

    return shading_kernel(aniso, VIS_NONE, ratio)


# --- host ------------------------------------------------------------------------------------


@dataclass
class LtcTables:
    iso: IsoTable
    aniso: AnisoTable  # an empty struct when not loaded


_TABLES: dict[tuple[str, bool], LtcTables] = {}
ANISO_TABLE = tables.DATA / "ltc_aniso.npz"


def aniso_table_available() -> bool:
    return ANISO_TABLE.exists()


def load_tables(device: str, aniso: bool, source: str = "scene") -> LtcTables:
    """The tables a scene needs, cached per device; anisotropic only when asked for."""
    key = (device, aniso)
    if key not in _TABLES:
        if aniso and not aniso_table_available():
            from usd_scenes.render import MethodUnavailable

            raise MethodUnavailable(
                f"{source}: has anisotropic materials but the anisotropic LTC table {ANISO_TABLE} is "
                f"missing; fit it with `python -m warp_ltc.fit aniso`, or render with --method pt")
        iso = _TABLES[(device, False)].iso if (device, False) in _TABLES else tables.load_iso_table(device)
        _TABLES[key] = LtcTables(iso, tables.load_aniso_table(device) if aniso else AnisoTable())
    return _TABLES[key]


def samples_grid(spp: int) -> int:
    """k of the k x k camera-ray grid per pixel."""
    return max(1, math.isqrt(max(int(spp), 1)))


def render_ltc(dscene: DeviceScene, ltc: LtcScene, tabs: LtcTables, camera, width: int, height: int,
               spp: int = 1, aniso: bool | None = None, refine: int | None = None,
               neighbours: bool = False, msaa: int = 0) -> tuple[np.ndarray, dict]:
    """Shade a width x height image; returns ((H, W, 3) float32, stats). aniso defaults to
    dscene.has_aniso; pass True to force the anisotropic kernel (tabs must hold its table).
    refine: edge refinement (camera_kernel; default DEFAULT_EDGE_REFINE, 1 = off); neighbours:
    at one ray per pixel, find edges against the neighbouring pixels' rays; msaa: multisample
    the edge pixels (camera_kernel.msaa_kernel)."""
    from .camera_launch import VIS_NONE, launch_shading, parse_edge_refine, refined_rays

    aniso = dscene.has_aniso if aniso is None else aniso
    k = samples_grid(spp)
    refine = parse_edge_refine(refine)
    img, _, seconds, edges = launch_shading(dscene, ltc, None, tabs, camera, width, height, k, aniso, VIS_NONE, refine,
                                            neighbours, msaa)
    n_lights = int(dscene.stats["lights"]) - int(dscene.data.dome >= 0)
    rays = refined_rays(width, height, k, refine, edges, neighbours)
    evals = rays * n_lights
    stats = {"seconds": seconds, "camera_rays": rays, "light_pixel_evaluations": evals, "edge_refine": refine,
             "edge_pixels": edges, "edge_neighbours": neighbours, "edge_msaa": msaa, "ltc_ratio": bool(ltc.data.ratio), "evaluations_per_second": evals / max(seconds, 1e-12),
             "aniso_kernel": aniso, **ltc.stats}
    return img, stats


def render_scene(scene, dscene: DeviceScene, opts, force_triangles: bool = False) -> tuple[np.ndarray, dict]:
    """The registered `ltc` method: tables, light data, compile, shade; with stages/skipped."""
    from usd_scenes.render import image_size
    from . import camera_launch

    stages, skipped = {}, {}
    t = time.perf_counter()
    tabs = load_tables(dscene.device, dscene.has_aniso, scene.source)
    stages["ltc_tables"] = time.perf_counter() - t
    if not dscene.has_aniso:
        skipped["aniso_table"] = "every material is isotropic"
    t = time.perf_counter()
    tri = bool(force_triangles or opts.extra.get("mesh_triangles", False))
    ltc = dscene.cached(("ltc_light_data", tri), lambda: shade_data.build(scene, dscene, force_triangles=tri))
    ltc.data.ratio = shade_data.parse_ltc_ratio(opts.extra.get("ltc_ratio", True))
    stages["ltc_light_data"] = time.perf_counter() - t
    t = time.perf_counter()
    wp.load_module(shade_kernel(dscene.has_aniso, bool(ltc.data.ratio)).module, device=dscene.device)
    stages["compile"] = time.perf_counter() - t
    w, h = image_size(scene, opts)
    img, stats = render_ltc(dscene, ltc, tabs, scene.camera, w, h, opts.spp, refine=opts.extra.get("edge_refine"),
                            neighbours=bool(opts.extra.get("edge_neighbours", False)),
                            msaa=camera_launch.parse_edge_msaa(opts.extra.get("edge_msaa")))
    stages["ltc_shade"] = stats["seconds"]
    skipped["shadows"] = "ltc is unshadowed (ltc-shadow adds visibility)"
    if dscene.data.dome >= 0:
        import warnings

        skipped["dome_lighting"] = "LTC integrates polygonal lights; the dome is seen by the camera but lights nothing"
        warnings.warn(f"{scene.source}: --method ltc does not light surfaces with the DomeLight; use pt", stacklevel=2)
    if not any(lt.kind == LightKind.MESH for lt in scene.lights):
        skipped["mesh_lights"] = "no mesh lights"
    if not scene.curves:
        skipped["hair"] = "no curves in the scene"
    stats.update(stages=stages, skipped=skipped)
    return img, stats
