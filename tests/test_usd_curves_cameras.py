"""usd_scenes.load: BasisCurves, cameras, render settings, stage metrics, bundled scenes.

Each test authors a small stage with pxr, loads it and checks one property against a value
computed here independently (numpy matrices, the UsdLux / UsdPreviewSurface formulas).
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from conftest import add_preview_material, add_quad, assert_load_fails, rot_y

pxr = pytest.importorskip("pxr")
from pxr import Gf, UsdGeom, UsdRender, UsdShade  # noqa: E402

import usd_scenes  # noqa: E402
from usd_scenes.scene import LightKind  # noqa: E402


# ---------------------------------------------------------------- curves


def _curves(stage, counts, interp=None, widths=None, ctype="linear", basis=None):
    c = UsdGeom.BasisCurves.Define(stage, "/Hair")
    n = sum(counts)
    c.CreatePointsAttr([(0.1 * i, float(i), 0.0) for i in range(n)])
    c.CreateCurveVertexCountsAttr(counts)
    c.CreateTypeAttr(ctype)
    if basis:
        c.CreateBasisAttr(basis)
    if widths is not None:
        c.CreateWidthsAttr(widths)
        c.SetWidthsInterpolation(interp)
    return c


def test_45_curves_vertex_widths_and_transform(usd_stage):
    stage, path = usd_stage()
    c = _curves(stage, [3, 2], "vertex", [1, 2, 3, 4, 5])
    c.AddScaleOp().Set(Gf.Vec3f(2, 2, 2))
    stage.Save()
    cv = usd_scenes.load(path).curves[0]
    np.testing.assert_array_equal(cv.vertex_counts, [3, 2])
    np.testing.assert_allclose(cv.widths, 2.0 * np.array([1, 2, 3, 4, 5]))
    np.testing.assert_allclose(cv.points[4], [0.8, 8.0, 0.0], rtol=1e-6)
    assert (cv.curve_type, cv.wrap) == ("linear", "nonperiodic")


def test_46_curves_constant_and_uniform_widths(usd_stage):
    stage, path = usd_stage()
    _curves(stage, [2, 3], "constant", [0.25])
    stage.Save()
    np.testing.assert_allclose(usd_scenes.load(path).curves[0].widths, [0.25])
    stage, path = usd_stage()
    _curves(stage, [2, 3], "uniform", [0.5, 0.1])
    stage.Save()
    np.testing.assert_allclose(usd_scenes.load(path).curves[0].widths, [0.5, 0.5, 0.1, 0.1, 0.1])


def test_47_cubic_varying_widths_resampled(usd_stage):
    stage, path = usd_stage()
    # One cubic bezier curve of 7 vertices = 2 segments = 3 segment ends.
    _curves(stage, [7], "varying", [1.0, 2.0, 5.0], ctype="cubic", basis="bezier")
    stage.Save()
    cv = usd_scenes.load(path).curves[0]
    assert (cv.curve_type, cv.basis) == ("cubic", "bezier")
    want = np.interp(np.linspace(0, 1, 7), [0, 0.5, 1], [1, 2, 5])
    np.testing.assert_allclose(cv.widths, want, rtol=1e-6)


def test_48_curve_counts_must_match_points(usd_stage):
    stage, path = usd_stage()
    _curves(stage, [3, 2]).CreateCurveVertexCountsAttr([3, 3])
    assert_load_fails(stage, path, "/Hair", "curveVertexCounts")


def test_49_curves_bound_material(usd_stage):
    stage, path = usd_stage()
    c = _curves(stage, [2])
    UsdShade.MaterialBindingAPI.Apply(c.GetPrim()).Bind(
        add_preview_material(stage, "/HairMat", "warp:hair", eumelanin=0.5))
    stage.Save()
    scene = usd_scenes.load(path)
    assert scene.materials[scene.curves[0].material].hair["eumelanin"] == pytest.approx(0.5)


# ---------------------------------------------------------------- camera, settings, stage


def _camera(stage, path, focal=35.0, h=24.0, v=13.5, clip=(0.5, 50.0), tz=5.0):
    cam = UsdGeom.Camera.Define(stage, path)
    cam.CreateFocalLengthAttr(focal)
    cam.CreateHorizontalApertureAttr(h)
    cam.CreateVerticalApertureAttr(v)
    cam.CreateClippingRangeAttr(Gf.Vec2f(*clip))
    cam.AddTranslateOp().Set(Gf.Vec3d(0, 1, tz))
    cam.AddRotateYOp().Set(30.0)
    return cam


def test_50_camera_round_trip(usd_stage):
    stage, path = usd_stage()
    _camera(stage, "/Cam")
    stage.Save()
    cam = usd_scenes.load(path).camera
    assert cam.path == "/Cam" and cam.projection == "perspective"
    assert (cam.focal_length, cam.horizontal_aperture, cam.vertical_aperture) == pytest.approx(
        (35.0, 24.0, 13.5))
    assert cam.clipping_range == pytest.approx((0.5, 50.0))
    want = np.eye(4)
    want[:3, :3], want[:3, 3] = rot_y(30), [0, 1, 5]
    np.testing.assert_allclose(cam.xform, want, atol=1e-6)


def test_51_render_settings_pick_camera_and_resolution(usd_stage):
    stage, path = usd_stage()
    _camera(stage, "/A", focal=20.0)
    _camera(stage, "/B", focal=80.0)
    settings = UsdRender.Settings.Define(stage, "/Render/S")
    settings.CreateResolutionAttr(Gf.Vec2i(320, 180))
    settings.CreateCameraRel().SetTargets(["/B"])
    stage.Save()
    scene = usd_scenes.load(path)
    assert scene.camera.path == "/B" and scene.camera.focal_length == pytest.approx(80.0)
    assert scene.resolution == (320, 180)


def test_52_first_camera_without_settings(usd_stage):
    stage, path = usd_stage()
    _camera(stage, "/A", focal=20.0)
    _camera(stage, "/B", focal=80.0)
    stage.Save()
    scene = usd_scenes.load(path)
    assert scene.camera.path == "/A" and scene.resolution is None


def test_53_default_camera_frames_the_bounds(usd_stage):
    stage, path = usd_stage()
    add_quad(stage, "/Q", size=4.0).AddTranslateOp().Set(Gf.Vec3d(10, 0, -3))
    stage.Save()
    scene = usd_scenes.load(path)
    cam = scene.camera
    lo, hi = scene.bounds()
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                        for z in (lo[2], hi[2])], dtype=np.float64)
    local = (np.linalg.inv(cam.xform.astype(np.float64)) @ np.c_[corners, np.ones(8)].T).T
    assert np.all(local[:, 2] < -cam.clipping_range[0])  # in front (camera looks along -Z)
    assert np.all(local[:, 2] > -cam.clipping_range[1])
    # perspective projection onto the film, in aperture units
    fx = cam.focal_length * local[:, 0] / -local[:, 2]
    fy = cam.focal_length * local[:, 1] / -local[:, 2]
    assert np.all(np.abs(fx) <= cam.horizontal_aperture / 2)
    assert np.all(np.abs(fy) <= cam.vertical_aperture / 2)
    np.testing.assert_allclose(cam.xform[:3, :3].T @ cam.xform[:3, :3], np.eye(3), atol=1e-6)


@pytest.mark.parametrize("up, mpu", [("Y", 1.0), ("Z", 0.01)])
def test_54_up_axis_and_meters_per_unit(usd_stage, up, mpu):
    stage, path = usd_stage(up=up, mpu=mpu)
    add_quad(stage, "/Q")
    stage.Save()
    scene = usd_scenes.load(path)
    assert scene.up_axis == up and scene.meters_per_unit == pytest.approx(mpu)


def test_55_invisible_prims_are_not_loaded(usd_stage):
    stage, path = usd_stage()
    add_quad(stage, "/Shown")
    add_quad(stage, "/Hidden").CreateVisibilityAttr("invisible")
    stage.Save()
    assert [m.path for m in usd_scenes.load(path).meshes] == ["/Shown"]


# ---------------------------------------------------------------- bundled scenes


def _bundled(name):
    from pathlib import Path

    return str(Path(usd_scenes.default_scene_path()).with_name(name))


BUNDLED = ["default.usda", "lambert_rect.usda", "lambert_sphere.usda", "lambert_disk.usda",
           "shadow_box.usda", "mesh_light.usda", "dome.usda", "dome_texture.usda"]


@pytest.mark.parametrize("name", BUNDLED)
def test_56_bundled_scene_loads_cleanly(name):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        scene = usd_scenes.load(_bundled(name))
    assert scene.skipped == [] and scene.meshes and scene.lights
    assert scene.camera.path != "<default>" and scene.resolution is not None
    for mesh in scene.meshes:
        assert np.all(np.isfinite(mesh.points)) and len(mesh.triangles) > 0
    for light in scene.lights:
        assert np.all(np.isfinite(light.radiance)) and max(light.radiance) > 0


def test_57_default_scene_shows_off_the_library():
    scene = usd_scenes.load(usd_scenes.default_scene_path())
    kinds = {lt.kind for lt in scene.lights}
    assert {LightKind.RECT, LightKind.DISK, LightKind.SPHERE} <= kinds
    assert scene.triangle_count < 20_000 and scene.resolution == (640, 360)
    assert scene.up_axis == "Y" and scene.meters_per_unit == 1.0
    metal = [m for m in scene.meshes if m.material >= 0 and scene.materials[m.material].anisotropic]
    assert metal and scene.materials[metal[0].material].metallic == 1.0
    assert metal[0].tangents is not None
    # brushed tangents lie in the surface: orthogonal to the shading normals
    dots = np.abs(np.sum(metal[0].tangents * metal[0].normals, axis=-1))
    assert dots.max() < 1e-4


def test_58_lambert_scenes_are_pure_lambertian():
    for name in ["lambert_rect.usda", "lambert_sphere.usda", "lambert_disk.usda"]:
        scene = usd_scenes.load(_bundled(name))
        (floor,) = scene.meshes
        mat = scene.materials[floor.material]
        assert mat.diffuse == pytest.approx((0.5, 0.5, 0.5)) and max(mat.f0) == 0.0
        (light,) = scene.lights
        assert light.radiance == pytest.approx((10.0, 10.0, 10.0))
        np.testing.assert_allclose(light.xform[:3, 3], [0, 2, 0], atol=1e-6)


def test_59_latlong_reference_matches_openexr_convention():
    from usd_scenes.load_lights import latlong_uv

    # OpenEXR: longitude 0 = +Z, +pi/2 = +X; pixel min.x has longitude +pi; top row = +Y.
    dirs = np.array([[0, 0, 1], [1, 0, 0], [0, 0, -1], [-1, 0, 0], [0, 1, 0], [0, -1, 0]], float)
    u, v = latlong_uv(dirs).T
    np.testing.assert_allclose(u[:4], [0.5, 0.25, 0.0, 0.75], atol=1e-12)
    np.testing.assert_allclose(v, [0.5, 0.5, 0.5, 0.5, 0.0, 1.0], atol=1e-12)


def test_60_bundled_dome_texture_sun_towards_plus_x():
    from usd_scenes.load_lights import latlong_uv

    light = usd_scenes.load(_bundled("dome_texture.usda")).lights[0]
    h, w, _ = light.texture.shape
    row, col = np.unravel_index(np.argmax(light.texture[..., 0]), (h, w))
    sun = np.array([math.cos(math.radians(36)), math.sin(math.radians(36)), 0.0])
    u, v = latlong_uv(sun)
    assert abs((col + 0.5) / w - u) < 0.06 and abs((row + 0.5) / h - v) < 0.08


def test_61_broken_reference_is_an_error(usd_stage):
    stage, path = usd_stage()
    stage.DefinePrim("/A").GetReferences().AddReference("./does_not_exist.usda")
    assert_load_fails(stage, path, "/A", "references/sublayers")


def test_62_usdc_round_trip(usd_stage, tmp_path):
    stage, _ = usd_stage()
    add_quad(stage, "/Q", size=3.0)
    path = str(tmp_path / "binary.usdc")
    stage.GetRootLayer().Export(path)
    mesh = usd_scenes.load(path).meshes[0]
    assert mesh.points[:, 0].max() == pytest.approx(1.5) and len(mesh.triangles) == 2
