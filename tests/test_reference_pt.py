"""Reference PT against closed forms: a Lambert floor under rect, disk and sphere lights."""

import numpy as np
import pytest

import usd_scenes
from closed_forms import disk_polygon, pixel_floor_points, polygon_irradiance, sphere_irradiance
from conftest import DEVICES
from usd_scenes.render import RenderOptions, render_with_stats
from warp_ltc.camera import camera_data

RES = (20, 20)
SPP = 256
ALBEDO = 0.5
UP = np.array([0.0, 1.0, 0.0])


def data_path(name):
    return name if "/" in name else usd_scenes.default_scene_path().replace("default.usda", name)


def render_direct(name, spp=SPP, device="cpu", **extra):
    scene = usd_scenes.load(data_path(name))
    opts = RenderOptions(spp=spp, max_depth=1, device=device, resolution=RES, extra=extra)
    img, stats = render_with_stats(scene, "pt", opts)
    return scene, img.astype(np.float64), stats


def light_frame(light):
    m = np.asarray(light.xform, np.float64)
    return m[:3, 3], m[:3, 0], m[:3, 1], m[:3, 2]


def assert_matches(img, var, expected, mask):
    """Per pixel within 5 sigma (a false alarm is ~1e-6 per pixel) and the image mean
    within 3 sigma, so a bias of a fraction of the noise still fails."""
    sigma = np.sqrt(var[mask]) + 1e-7 * expected[mask]
    z = (img[mask] - expected[mask]) / sigma
    assert np.abs(z).max() < 5.0, f"worst pixel z = {np.abs(z).max():.2f}"
    mean_z = (img[mask] - expected[mask]).sum() / np.sqrt(var[mask].sum())
    assert abs(mean_z) < 3.0, f"image mean off by {mean_z:.2f} sigma"


def expected_image(scene, e_over_l_fn):
    pts = pixel_floor_points(camera_data(scene.camera, *RES), *RES)
    lo, hi = scene.meshes[0].points.min(0), scene.meshes[0].points.max(0)
    on_floor = np.all((pts >= lo - 1e-9) & (pts <= hi + 1e-9), axis=-1)  # top rows see past the edge
    e = np.where(on_floor, e_over_l_fn(pts.reshape(-1, 3)).reshape(pts.shape[:3]), 0.0).mean(axis=2)
    radiance = np.array(scene.lights[0].radiance)
    return (ALBEDO / np.pi) * e[..., None] * radiance[None, None, :]


@pytest.mark.parametrize("device", DEVICES)
def test_rect_light_matches_lambert_polygon_formula(device):
    scene, img, stats = render_direct("lambert_rect.usda", device=device)
    c, x, y, _ = light_frame(scene.lights[0])
    hw, hh = 0.5 * scene.lights[0].width, 0.5 * scene.lights[0].height
    quad = np.array([c - hw * x - hh * y, c + hw * x - hh * y, c + hw * x + hh * y, c - hw * x + hh * y])
    exp = expected_image(scene, lambda p: polygon_irradiance(p, UP, quad))
    assert_matches(img, stats["_variance_of_mean"], exp, np.ones(RES[::-1] + (3,), bool))
    assert stats["rejected_samples"] == 0


@pytest.mark.parametrize("device", DEVICES)
def test_disk_light_matches_polygonised_closed_form(device):
    scene, img, stats = render_direct("lambert_disk.usda", device=device)
    c, x, y, _ = light_frame(scene.lights[0])
    poly = disk_polygon(c, x, y, scene.lights[0].radius)
    exp = expected_image(scene, lambda p: polygon_irradiance(p, UP, poly))
    assert_matches(img, stats["_variance_of_mean"], exp, np.ones(RES[::-1] + (3,), bool))


@pytest.mark.parametrize("device", DEVICES)
def test_sphere_light_matches_closed_form(device):
    scene, img, stats = render_direct("lambert_sphere.usda", device=device)
    light = scene.lights[0]
    c = light_frame(light)[0]
    exp = expected_image(scene, lambda p: sphere_irradiance(p, UP, c, light.radius))
    # Pixels that see the light itself (or its rim, dilated by a pixel) are not floor pixels.
    cam = camera_data(scene.camera, *RES)
    o = np.array(cam.origin, np.float64)
    pts = pixel_floor_points(cam, *RES)
    d = pts - o
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    oc = o - c
    b = d @ oc
    sees = ((b * b - (oc @ oc - light.radius**2)) > 0).any(-1)
    sees = np.pad(sees, 1)
    sees = sees[1:-1, 1:-1] | sees[:-2, 1:-1] | sees[2:, 1:-1] | sees[1:-1, :-2] | sees[1:-1, 2:]
    floor = np.broadcast_to(~sees[..., None], img.shape)
    assert 0.5 * floor.size < floor.sum() < floor.size
    assert_matches(img, stats["_variance_of_mean"], exp, floor)


def cylinder_variant(tmp_path):
    """lambert_rect.usda with its light replaced by a CylinderLight (no closed form needed:
    the strategies below check its sampling density against BSDF sampling)."""
    from pxr import Gf, Usd, UsdGeom, UsdLux

    path = tmp_path / "cylinder.usda"
    stage = Usd.Stage.Open(data_path("lambert_rect.usda"))
    stage.RemovePrim("/World/Light")
    cyl = UsdLux.CylinderLight.Define(stage, "/World/Cylinder")
    cyl.CreateRadiusAttr(0.3)
    cyl.CreateLengthAttr(2.0)
    cyl.CreateIntensityAttr(10.0)
    UsdGeom.Xformable(cyl).AddTranslateOp().Set(Gf.Vec3d(0, 1.5, 0))
    stage.Export(str(path))
    return str(path)


@pytest.mark.parametrize("scene_name", ["default.usda", "mesh_light.usda", "dome_texture.usda", "cylinder"])
@pytest.mark.parametrize("mode", [1, 2])
def test_light_only_and_bsdf_only_agree_with_mis(scene_name, mode, tmp_path):
    """The three estimators of the same integral agree within their combined noise; each
    light type's sampling density is thereby checked against BSDF sampling."""
    name = cylinder_variant(tmp_path) if scene_name == "cylinder" else scene_name
    _, ref, s0 = render_direct(name, spp=64)
    _, img, s1 = render_direct(name, spp=64, mis_mode=mode)
    var = s0["_variance_of_mean"] + s1["_variance_of_mean"]
    assert ref.max() > 0
    diff = (img - ref).sum() / np.sqrt(var.sum())
    assert abs(diff) < 4.0, f"strategy {mode} differs from MIS by {diff:.2f} sigma"


@pytest.mark.parametrize("device", DEVICES)
def test_same_seed_same_image_other_seed_other_image(device):
    scene = usd_scenes.load(data_path("default.usda"))
    opts = lambda seed: RenderOptions(spp=2, max_depth=3, device=device, resolution=(16, 9), seed=seed)  # noqa: E731
    a, _ = render_with_stats(scene, "pt", opts(7))
    b, _ = render_with_stats(scene, "pt", opts(7))
    c, _ = render_with_stats(scene, "pt", opts(8))
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


@pytest.mark.parametrize("device", DEVICES)
def test_white_furnace_under_constant_dome(device):
    """A Lambert sphere of albedo 0.5 under a unit dome reflects 0.5 at any depth-1 pixel."""
    scene, img, stats = render_direct("dome.usda", spp=64, device=device)
    le = np.array(scene.lights[0].radiance)
    albedo = np.array(scene.materials[0].diffuse)
    hit = np.pad(np.abs(img - le).max(-1) > 1e-6, 1)  # others see the dome itself
    # Erode by a pixel: silhouette pixels mix sphere and dome.
    on_sphere = hit[1:-1, 1:-1] & hit[:-2, 1:-1] & hit[2:, 1:-1] & hit[1:-1, :-2] & hit[1:-1, 2:]
    assert on_sphere.sum() > 20
    expected = np.broadcast_to(albedo * le, img.shape)[on_sphere]
    assert_matches(img[on_sphere], stats["_variance_of_mean"][on_sphere], expected, np.ones_like(expected, bool))
