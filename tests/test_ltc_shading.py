"""--method ltc against the reference PT (max_depth 1, no occluders) and against itself.

Bounds, each stated where it is used:
- diffuse: PT noise (5 sigma per pixel, 3 sigma on the image mean) plus, for disks and
  spheres, the proven polygonisation bound of light_shapes.py (the annulus between the
  24-gon's inner and outer circles), evaluated per pixel in float64;
- GGX: the iso table's measured irradiance error (TABLE_ISO_P90 / _P99 below);
- mesh lights: silhouette loop == per-triangle integration to float32 tolerance.
"""

import json

import numpy as np
import pytest

import usd_scenes
from benchmarks.pt_throughput import uv_sphere
from closed_forms import pixel_floor_points, polygon_irradiance
from usd_scenes.render import MethodUnavailable, RenderOptions, render_with_stats
from usd_scenes.scene import Camera, Light, LightKind, Material, Mesh, Scene
from warp_ltc import shade
from warp_ltc.camera import camera_data

RES = (20, 20)
PT_SPP = 256
LTC_SPP = 64  # an 8 x 8 grid of camera rays per pixel, to box-filter like the PT
UP = np.array([0.0, 1.0, 0.0])
# benchmarks/ltc_tables.py irradiance, iso, 2000 random polygons (seed 3, 960 kept), measured 2026-12-13:
# |E_ltc - E| / E percentiles. The table fits the lobe without Fresnel, so it bounds F0 = 1.
TABLE_ISO_P90 = 0.307
TABLE_ISO_P99 = 1.27


def data_path(name):
    return usd_scenes.default_scene_path().replace("default.usda", name)


def render(scene, method, spp, **extra):
    opts = RenderOptions(spp=spp, max_depth=1, device="cpu", resolution=RES, extra=extra)
    img, stats = render_with_stats(scene, method, opts)
    return img.astype(np.float64), stats


def floor_only(scene, sphere=None):
    """Pixels whose whole footprint is floor and does not see the light's bounding sphere."""
    cam = camera_data(scene.camera, *RES)
    pts = pixel_floor_points(cam, *RES)
    lo, hi = scene.meshes[0].points.min(0), scene.meshes[0].points.max(0)
    ok = np.all((pts >= lo - 1e-9) & (pts <= hi + 1e-9), axis=-1).all(-1)
    if sphere is not None:
        o = np.array(cam.origin, np.float64)
        d = pts - o
        d /= np.linalg.norm(d, axis=-1, keepdims=True)
        oc = o - sphere[0]
        b = d @ oc
        sees = np.pad(((b * b - (oc @ oc - sphere[1] ** 2)) > 0).any(-1), 1)
        sees = sees[1:-1, 1:-1] | sees[:-2, 1:-1] | sees[2:, 1:-1] | sees[1:-1, :-2] | sees[1:-1, 2:]
        ok &= ~sees
    return np.broadcast_to(ok[..., None], RES[::-1] + (3,))


def annulus_bound(scene, albedo):
    """Per-pixel |polygon - circle| bound of a 24-gon disk: albedo/pi x L x E/L of the annulus
    between its inner and outer circles (light_shapes.py), for the disk or the sphere's cap."""
    light = scene.lights[0]
    m = np.asarray(light.xform, np.float64)
    c, x, y = m[:3, 3], m[:3, 0], m[:3, 1]
    step = 2 * np.pi / 24
    r_out = light.radius * np.sqrt(step / np.sin(step))
    r_in = r_out * np.cos(step / 2)
    pts = pixel_floor_points(camera_data(scene.camera, *RES), *RES).reshape(-1, 3)
    ang = np.linspace(0, 2 * np.pi, 2048, endpoint=False)
    e = np.zeros(len(pts))
    for i, p in enumerate(pts):
        cc, xx, yy, rr = c, x, y, 1.0
        if light.kind == LightKind.SPHERE:  # the tangent-cone circle, facing p
            d = c - p
            d2 = d @ d
            a = d / np.sqrt(d2)
            xx = np.cross(a, [0.0, 0.0, 1.0] if abs(a[2]) < 0.9 else [1.0, 0.0, 0.0])
            xx /= np.linalg.norm(xx)
            yy = np.cross(a, xx)
            cc, rr = c - d * light.radius**2 / d2, np.sqrt((d2 - light.radius**2) / d2)
        ring = lambda r: cc + rr * r * (np.cos(ang)[:, None] * xx + np.sin(ang)[:, None] * yy)  # noqa: E731
        e[i] = polygon_irradiance(p[None], UP, ring(r_out))[0] - polygon_irradiance(p[None], UP, ring(r_in))[0]
    e = e.reshape(RES[1], RES[0], -1).max(-1)  # the worst point of each pixel's footprint
    return (albedo / np.pi) * e[..., None] * np.asarray(light.radiance)[None, None]


def assert_within(img, ref, var, mask, bound=0.0):
    """|img - ref| <= 5 sigma + bound per pixel, and the image mean within 3 sigma + bound."""
    bound = np.broadcast_to(bound, img.shape)[mask]
    diff, sigma = (img - ref)[mask], np.sqrt(var[mask]) + 1e-6 * np.abs(ref[mask])
    excess = np.abs(diff) - bound
    assert (excess <= 5 * sigma).all(), f"worst pixel {np.max(excess / sigma):.2f} sigma beyond the bound"
    mean_excess = max(abs(diff.sum()) - bound.sum(), 0.0) / np.sqrt(var[mask].sum())
    assert mean_excess < 3.0, f"image mean off by {mean_excess:.2f} sigma beyond the bound"


# --- diffuse -----------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["lambert_rect.usda", "lambert_disk.usda", "lambert_sphere.usda", "mesh_light.usda"])
def test_01_diffuse_matches_pt(name):
    scene = usd_scenes.load(data_path(name))
    img, stats = render(scene, "ltc", LTC_SPP)
    ref, pstats = render(scene, "pt", PT_SPP)
    light = scene.lights[0]
    kind, sphere = light.kind, None
    if kind == LightKind.SPHERE:
        sphere = (np.asarray(light.xform)[:3, 3], light.radius)
    elif kind == LightKind.MESH:
        p = scene.meshes[light.mesh].points.astype(np.float64)
        sphere = (p.mean(0), np.linalg.norm(p - p.mean(0), axis=1).max())
    mask = floor_only(scene, sphere)
    assert mask.mean() > 0.5
    bound = annulus_bound(scene, 0.5) if kind in (LightKind.DISK, LightKind.SPHERE) else 0.0
    assert_within(img, ref, pstats["_variance_of_mean"], mask, bound)
    assert stats["method"] == "ltc" and np.isfinite(img).all()


# --- GGX ---------------------------------------------------------------------------------------


def look_at(eye, target):
    eye, target = np.asarray(eye, np.float64), np.asarray(target, np.float64)
    z = (eye - target) / np.linalg.norm(eye - target)
    x = np.cross([0.0, 1.0, 0.0], z)
    x /= np.linalg.norm(x)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = x, np.cross(z, x), z, eye
    return m


def glossy_scene(alpha_x, alpha_y, f0, diffuse=(0.0, 0.0, 0.0), lights=None):
    """A GGX floor under a tilted 1.5 x 0.8 rect light of radiance 10, seen from 45 degrees."""
    pts = np.array([[-10, 0, 10], [10, 0, 10], [10, 0, -10], [-10, 0, -10]], np.float32)
    floor = Mesh("/floor", pts, np.array([[0, 1, 2], [0, 2, 3]], np.int32), material=0)
    c, s = np.cos(0.5), np.sin(0.5)
    xf = np.eye(4)
    xf[:3, :3] = np.array([[1, 0, 0], [0, c, -s], [0, s, c]]) @ np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]])
    xf[:3, 3] = (0.0, 1.5, -1.0)
    light = Light("/light", LightKind.RECT, (10.0, 10.0, 10.0), xf, width=1.5, height=0.8)
    mat = Material("/m", diffuse=diffuse, f0=f0, alpha_x=alpha_x, alpha_y=alpha_y)
    cam = Camera(xform=look_at((0, 3, 2.5), (0, 0, -0.8)), focal_length=25, clipping_range=(0.05, 100))
    return Scene("glossy", [floor], lights or [light], [mat], camera=cam, resolution=(16, 16))


def energy_errors(img, ref):
    """Energy-weighted mean relative error sum|d| / sum(ref), and the worst relative error
    over the highlight (ref >= 10% of its maximum)."""
    hl = ref >= 0.1 * ref.max()
    return np.abs(img - ref).sum() / ref.sum(), np.max(np.abs(img - ref)[hl] / ref[hl])


@pytest.mark.parametrize("alpha", [0.1, 0.3, 0.6])
def test_02_ggx_iso_metal_matches_pt_within_table_error(alpha):
    """F0 = 1 (the table's magnitude, no Schlick term): the energy-weighted error is within the
    table's p90 and no highlight pixel is worse than its p99 (PT noise is < 0.6% here)."""
    scene = glossy_scene(alpha, alpha, (1.0, 1.0, 1.0))
    img, _ = render_with_stats(scene, "ltc", RenderOptions(spp=LTC_SPP, device="cpu"))
    ref, _ = render_with_stats(scene, "pt", RenderOptions(spp=1024, max_depth=1, device="cpu"))
    l1, worst = energy_errors(img[..., 0].astype(np.float64), ref[..., 0].astype(np.float64))
    assert l1 <= TABLE_ISO_P90, f"energy-weighted error {l1:.3f}"
    assert worst <= TABLE_ISO_P99, f"worst highlight pixel {worst:.3f}"


def test_03_specular_is_f0_magnitude_plus_one_minus_f0_fresnel():
    """Channels with F0 = 1, 0.5 and 0.04 give M, (M + Fr)/2 and 0.04 M + 0.96 Fr exactly."""
    img, _ = render_with_stats(glossy_scene(0.3, 0.3, (1.0, 0.5, 0.04)), "ltc", RenderOptions(spp=1, device="cpu"))
    m, fr = img[..., 0].astype(np.float64), 2.0 * img[..., 1] - img[..., 0]
    np.testing.assert_allclose(img[..., 2], 0.04 * m + 0.96 * fr, rtol=1e-4, atol=1e-6 * m.max())
    assert fr.min() >= -1e-6 * m.max() and fr.max() < m.max()


@pytest.mark.skipif(not shade.aniso_table_available(), reason="the anisotropic LTC table is not fitted yet")
@pytest.mark.parametrize("ax_ay", [(0.4, 0.1), (0.1, 0.5)])
def test_04_ggx_aniso_matches_pt_within_table_error(ax_ay):
    """As test 02, with the aniso table's error measured here (benchmarks/ltc_tables.py
    irradiance on 300 random polygons, the same metric as TABLE_ISO_P90/P99)."""
    from benchmarks.ltc_tables import irradiance
    from warp_ltc import tables

    meas = irradiance(300, True, {}, tables.load_aniso_table(), seed=4, compare=False)["ours"]
    scene = glossy_scene(*ax_ay, (1.0, 1.0, 1.0))
    img, stats = render_with_stats(scene, "ltc", RenderOptions(spp=LTC_SPP, device="cpu"))
    ref, _ = render_with_stats(scene, "pt", RenderOptions(spp=1024, max_depth=1, device="cpu"))
    l1, worst = energy_errors(img[..., 0].astype(np.float64), ref[..., 0].astype(np.float64))
    assert stats["aniso_kernel"]
    assert l1 <= meas["p90"], f"energy-weighted error {l1:.3f} > table p90 {meas['p90']:.3f}"
    assert worst <= meas["p99"], f"worst highlight pixel {worst:.3f} > table p99 {meas['p99']:.3f}"


@pytest.mark.parametrize("ax, ay, f0, bound", [
    (0.3, 0.3, 1.0, 0.03),  # measured 1.3 % (plain LTC 9.7 %)
    (0.4, 0.1, 1.0, 0.06),  # 3.7 % (10.8 %; v1.4's table: 3.5 %, 14.4 %)
    (0.3, 0.3, 0.04, 0.05),  # 2.5 % (20.0 %: the tables' whole-lobe Fresnel)
])
def test_04b_ratio_correction_brings_ggx_close_to_pt(ax, ay, f0, bound):
    """With warp_ltc.ltc_ratio (the default) the GGX floor of tests 02/04 is within a few percent
    of the PT, energy-weighted and in its mean, where the plain LTC (also checked) is not. The
    anisotropic table ships, so no skip: a missing one fails here."""
    scene = glossy_scene(ax, ay, (f0,) * 3)
    ref, _ = render_with_stats(scene, "pt", RenderOptions(spp=1024, max_depth=1, device="cpu"))
    err = {}
    for on in (True, False):
        img, _ = render_with_stats(scene, "ltc", RenderOptions(spp=LTC_SPP, device="cpu", extra={"ltc_ratio": on}))
        l1, _ = energy_errors(img[..., 0].astype(np.float64), ref[..., 0].astype(np.float64))
        err[on] = (l1, abs(img[..., 0].sum() / ref[..., 0].sum() - 1.0))
    print(f"alpha {ax}/{ay}, F0 {f0}: energy-weighted error {err[False][0]:.3f} -> {err[True][0]:.3f}")
    assert err[True][0] <= bound and err[True][1] <= bound
    # The plain LTC's error, which the bound would not pass: 1.5x (since v1.5's aniso table, whose
    # plain error here is 10.8 %; 2x before) keeps that margin above the estimate's noise.
    assert err[False][0] > 1.5 * bound


@pytest.mark.skipif(shade.aniso_table_available(), reason="the anisotropic LTC table exists")
def test_05_aniso_scene_without_table_is_a_clear_error():
    with pytest.raises(MethodUnavailable, match="ltc_aniso.npz"):
        render_with_stats(glossy_scene(0.4, 0.1, (1.0, 1.0, 1.0)), "ltc", RenderOptions(spp=1, device="cpu"))


def test_06_isotropic_scene_skips_the_aniso_table():
    _, stats = render_with_stats(glossy_scene(0.3, 0.3, (1.0, 1.0, 1.0)), "ltc", RenderOptions(spp=1, device="cpu"))
    assert stats["aniso_kernel"] is False and "aniso_table" in stats["skipped"]


# --- mesh lights -------------------------------------------------------------------------------


def sphere_mesh_light_scene():
    scene = usd_scenes.load(data_path("mesh_light.usda"))
    scene.meshes[1] = uv_sphere((0.3, 1.2, 0.2), 0.4, 12, 24)  # welded at the poles on upload
    scene.meshes[1].light = 0
    return scene


@pytest.mark.parametrize("make", [lambda: usd_scenes.load(data_path("mesh_light.usda")), sphere_mesh_light_scene],
                         ids=["cube", "sphere"])
def test_07_silhouette_equals_per_triangle(make):
    scene = make()
    a, sa = render(scene, "ltc", 4)
    b, sb = render(scene, "ltc", 4, mesh_triangles=True)
    assert sa["mesh_lights_silhouette"] == 1 and sb["mesh_lights_per_triangle"] == 1
    assert a.max() > 0.01
    np.testing.assert_allclose(a, b, rtol=2e-5, atol=2e-6 * a.max())


# --- robustness and reporting ------------------------------------------------------------------


def test_08_grazing_and_horizon_cases_are_finite():
    """Lights cut by the floor plane, lying in it, and a camera grazing the floor."""
    xf = lambda p, rot=np.eye(3): np.block([[rot, np.asarray(p)[:, None]], [np.zeros((1, 3)), np.ones((1, 1))]])  # noqa: E731
    down = np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]], np.float64)
    lights = [
        Light("/cut", LightKind.RECT, (5.0,) * 3, xf((0, 0, -1), np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1.0]])), width=2, height=2),
        Light("/flat", LightKind.RECT, (5.0,) * 3, xf((1, 0, -2), down), width=1, height=1, two_sided=True),
        Light("/disk", LightKind.DISK, (5.0,) * 3, xf((-1, 0, -1)), radius=0.5, two_sided=True),
        Light("/sphere", LightKind.SPHERE, (5.0,) * 3, xf((0.5, 0, -0.5)), radius=0.3),
        Light("/cyl", LightKind.CYLINDER, (5.0,) * 3, xf((-0.5, 0.1, -0.3)), radius=0.1, length=1.0),
    ]
    scene = glossy_scene(0.05, 0.05, (0.9, 0.6, 0.3), diffuse=(0.4, 0.4, 0.4), lights=lights)
    scene.camera = Camera(xform=look_at((0, 0.02, 3), (0, 0, -2)), focal_length=20, clipping_range=(0.01, 100))
    img, _ = render_with_stats(scene, "ltc", RenderOptions(spp=4, device="cpu", resolution=(24, 12)))
    assert np.isfinite(img).all() and img.min() >= 0.0 and img.max() > 0.0


def test_09_cli_json_reports_stages(tmp_path, capsys):
    from usd_scenes.cli import main

    out = tmp_path / "x.exr"
    rc = main([data_path("mesh_light.usda"), "-o", str(out), "--method", "ltc", "--spp", "1", "--device", "cpu",
               "--resolution", "8", "8", "--json", "--no-preview"])
    report = json.loads(capsys.readouterr().out)
    assert rc == 0 and report["method"] == "ltc"
    assert {"ltc_tables", "ltc_light_data", "compile", "ltc_shade"} <= set(report["stages"])
    assert {"aniso_table", "shadows"} <= set(report["skipped"])


def test_10_aniso_kernel_shades_iso_materials_like_the_iso_kernel():
    """The aniso specialisation (run here with a stand-in table, so it is tested before the
    real one lands) sends isotropic materials through the same iso lookup."""
    from usd_scenes.device import upload
    from warp_ltc import shade_data, tables

    eye = np.tile(np.eye(3, dtype=np.float32), (8, 8, 8, 8, 1, 1))
    ones = np.ones((8,) * 4, np.float32)
    tabs = shade.LtcTables(tables.load_iso_table("cpu"), tables.aniso_table(eye, ones, 0 * ones, "cpu"))
    scene = glossy_scene(0.3, 0.3, (1.0, 0.5, 0.04), diffuse=(0.2, 0.2, 0.2))
    ds = upload(scene, "cpu")
    ltc = shade_data.build(scene, ds)
    a, sa = shade.render_ltc(ds, ltc, tabs, scene.camera, 16, 16, 1, aniso=True)
    b, sb = shade.render_ltc(ds, ltc, tabs, scene.camera, 16, 16, 1, aniso=False)
    assert sa["aniso_kernel"] and not sb["aniso_kernel"] and b.max() > 0
    np.testing.assert_array_equal(a, b)
