"""All lights of a scene behind one interface: pick a light, sample it, and evaluate the
density and emission that MIS needs when a BSDF-sampled ray finds a light.

UsdLux lights are pure emitters: they do not block rays (the analytic methods assume the
same), so a ray collects every light it passes before its first surface hit.
"""

import warp as wp

from usd_scenes.device import LightData, SceneData
from .light_sampling import (
    cylinder_intersect, cylinder_pdf, cylinder_sample, disk_intersect, disk_pdf, disk_sample,
    sphere_intersect, sphere_pdf, sphere_sample,
)
from .light_sampling_base import INF, LightSample, area_to_solid_angle, make_sample
from .spherical_rect import rect_intersect, rect_pdf, rect_sample
from .sampling import power_heuristic, sample_uniform_sphere, sample_uniform_triangle

RECT = wp.constant(0)
DISK = wp.constant(1)
SPHERE = wp.constant(2)
CYLINDER = wp.constant(3)
DOME = wp.constant(4)
MESH = wp.constant(5)


@wp.func
def upper_bound(cdf: wp.array(dtype=float), lo: int, hi: int, u: float) -> int:
    """First index i in [lo, hi) with cdf[i] > u (cdf increasing, cdf[hi-1] = 1)."""
    a = lo
    b = hi - 1
    while a < b:
        m = (a + b) // 2
        if cdf[m] > u:
            b = m
        else:
            a = m + 1
    return a


@wp.func
def light_select_pdf(scene: SceneData, li: int) -> float:
    return scene.light_cdf[li + 1] - scene.light_cdf[li]


# --- dome ------------------------------------------------------------------------------------


@wp.func
def dome_uv(scene: SceneData, wi: wp.vec3) -> wp.vec2:
    """Lat-long coordinates of a world direction (UsdLux / OpenEXR envmap convention): v = 0 at
    the dome's +Y pole, u = 0.5 towards +Z, u = 0.25 towards +X."""
    w = scene.dome_to_local * wi
    theta = wp.acos(wp.clamp(w[1], -1.0, 1.0))
    phi = wp.atan2(-w[0], w[2])
    return wp.vec2(0.5 + phi / (2.0 * wp.pi), theta / wp.pi)


@wp.func
def dome_dir(scene: SceneData, uv: wp.vec2) -> wp.vec3:
    theta = uv[1] * wp.pi
    phi = (uv[0] - 0.5) * 2.0 * wp.pi
    s = wp.sin(theta)
    local = wp.vec3(-s * wp.sin(phi), wp.cos(theta), s * wp.cos(phi))
    return wp.transpose(scene.dome_to_local) * local


@wp.func
def dome_radiance(scene: SceneData, wi: wp.vec3) -> wp.vec3:
    le = scene.lights[scene.dome].radiance
    if scene.dome_w == 0:
        return le
    uv = dome_uv(scene, wi)
    x = wp.clamp(int(uv[0] * float(scene.dome_w)), 0, scene.dome_w - 1)
    y = wp.clamp(int(uv[1] * float(scene.dome_h)), 0, scene.dome_h - 1)
    return wp.cw_mul(le, scene.dome_texels[y * scene.dome_w + x])


@wp.func
def dome_pdf(scene: SceneData, wi: wp.vec3) -> float:
    if scene.dome_w == 0:
        return 1.0 / (4.0 * wp.pi)
    uv = dome_uv(scene, wi)
    x = wp.clamp(int(uv[0] * float(scene.dome_w)), 0, scene.dome_w - 1)
    y = wp.clamp(int(uv[1] * float(scene.dome_h)), 0, scene.dome_h - 1)
    row = y * (scene.dome_w + 1)
    p_row = scene.dome_marginal[y + 1] - scene.dome_marginal[y]
    p_col = scene.dome_conditional[row + x + 1] - scene.dome_conditional[row + x]
    pdf_uv = p_row * p_col * float(scene.dome_w * scene.dome_h)
    s = wp.sin(uv[1] * wp.pi)
    if s <= 0.0:
        return 0.0
    return pdf_uv / (2.0 * wp.pi * wp.pi * s)


@wp.func
def dome_sample(scene: SceneData, u1: float, u2: float) -> LightSample:
    if scene.dome_w == 0:
        wi = sample_uniform_sphere(u1, u2)
        return make_sample(wi, INF, 1.0 / (4.0 * wp.pi), wi)
    y = upper_bound(scene.dome_marginal, 1, scene.dome_h + 1, u1) - 1
    row = y * (scene.dome_w + 1)
    x = upper_bound(scene.dome_conditional, row + 1, row + scene.dome_w + 1, u2) - row - 1
    # Uniform within the texel, reusing the remainders of u1 and u2.
    m0 = scene.dome_marginal[y]
    fy = (u1 - m0) / wp.max(scene.dome_marginal[y + 1] - m0, 1.0e-30)
    c0 = scene.dome_conditional[row + x]
    fx = (u2 - c0) / wp.max(scene.dome_conditional[row + x + 1] - c0, 1.0e-30)
    uv = wp.vec2((float(x) + wp.clamp(fx, 0.0, 1.0)) / float(scene.dome_w), (float(y) + wp.clamp(fy, 0.0, 1.0)) / float(scene.dome_h))
    wi = dome_dir(scene, uv)
    return make_sample(wi, INF, dome_pdf(scene, wi), wi)


# --- emitting triangles ----------------------------------------------------------------------


@wp.func
def triangle_normal(scene: SceneData, tri: int) -> wp.vec3:
    a = scene.points[scene.indices[3 * tri + 0]]
    b = scene.points[scene.indices[3 * tri + 1]]
    c = scene.points[scene.indices[3 * tri + 2]]
    return wp.normalize(wp.cross(b - a, c - a))


@wp.func
def mesh_light_sample(scene: SceneData, light: LightData, p: wp.vec3, u1: float, u2: float, u3: float) -> LightSample:
    k = upper_bound(scene.emit_cdf, light.tri_start, light.tri_start + light.tri_count, u1)
    tri = scene.emit_tris[k]
    b = sample_uniform_triangle(u2, u3)
    q = wp.mesh_eval_position(scene.mesh, tri, b[0], b[1])
    return area_to_solid_angle(p, q, triangle_normal(scene, tri), light.area, light.two_sided)


@wp.func
def mesh_light_pdf(light: LightData, wi: wp.vec3, t: float, n_geo: wp.vec3) -> float:
    cos_l = wp.max(wp.abs(wp.dot(wi, n_geo)), 1.0e-30)
    return t * t / (cos_l * light.area)


# --- dispatch --------------------------------------------------------------------------------


@wp.func
def sample_one_light(scene: SceneData, li: int, p: wp.vec3, u1: float, u2: float, u3: float) -> LightSample:
    light = scene.lights[li]
    if light.kind == RECT:
        return rect_sample(light, p, u1, u2)
    if light.kind == DISK:
        return disk_sample(light, p, u1, u2)
    if light.kind == SPHERE:
        return sphere_sample(light, p, u1, u2)
    if light.kind == CYLINDER:
        return cylinder_sample(light, p, u1, u2)
    if light.kind == DOME:
        return dome_sample(scene, u1, u2)
    return mesh_light_sample(scene, light, p, u1, u2, u3)


@wp.func
def light_radiance(scene: SceneData, li: int, wi: wp.vec3) -> wp.vec3:
    if scene.lights[li].kind == DOME:
        return dome_radiance(scene, wi)
    return scene.lights[li].radiance


@wp.func
def intersect_light(light: LightData, o: wp.vec3, d: wp.vec3) -> float:
    if light.kind == RECT:
        return rect_intersect(light, o, d)
    if light.kind == DISK:
        return disk_intersect(light, o, d)
    if light.kind == SPHERE:
        return sphere_intersect(light, o, d)
    if light.kind == CYLINDER:
        return cylinder_intersect(light, o, d)
    return INF


@wp.func
def analytic_light_pdf(light: LightData, p: wp.vec3, wi: wp.vec3, t: float) -> float:
    if light.kind == RECT:
        return rect_pdf(light, p, wi, t)
    if light.kind == DISK:
        return disk_pdf(light, p, wi, t)
    if light.kind == SPHERE:
        return sphere_pdf(light, p, wi, t)
    return cylinder_pdf(light, p, wi, t)


@wp.func
def farthest_light_hit(scene: SceneData, o: wp.vec3, d: wp.vec3) -> float:
    """The largest distance at which the ray meets an analytic light; 0 when it meets none."""
    t_far = float(0.0)
    for li in range(scene.num_lights):
        t = intersect_light(scene.lights[li], o, d)  # INF for misses, the dome and mesh lights
        if t < INF:
            t_far = wp.max(t_far, t)
    return t_far


@wp.func
def emission_along_ray(scene: SceneData, o: wp.vec3, d: wp.vec3, t_max: float, pdf_bsdf: float, use_mis: int) -> wp.vec3:
    """Radiance from the analytic lights a ray passes before t_max, MIS-weighted when the ray
    was BSDF-sampled (use_mis != 0) against the light-sampling density."""
    total = wp.vec3(0.0, 0.0, 0.0)
    for li in range(scene.num_lights):
        light = scene.lights[li]
        if light.kind == DOME or light.kind == MESH:
            continue
        t = intersect_light(light, o, d)
        if t < t_max:
            w = float(1.0)
            if use_mis != 0:
                w = power_heuristic(pdf_bsdf, light_select_pdf(scene, li) * analytic_light_pdf(light, o, d, t))
            total += w * light.radiance
    return total
