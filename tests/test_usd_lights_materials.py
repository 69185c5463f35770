"""usd_scenes.load: UsdLux lights and UsdPreviewSurface / hair materials.

Each test authors a small stage with pxr, loads it and checks one property against a value
computed here independently (numpy matrices, the UsdLux / UsdPreviewSurface formulas).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import add_preview_material, add_polygons, add_quad, load_quiet, rot_x

pxr = pytest.importorskip("pxr")
from pxr import Gf, UsdLux, UsdShade, Vt  # noqa: E402

import usd_scenes  # noqa: E402
from usd_scenes.scene import LightKind, MaterialKind  # noqa: E402


# ---------------------------------------------------------------- lights


def _one_light(usd_stage, schema=UsdLux.RectLight, **inputs):
    stage, path = usd_stage()
    light = schema.Define(stage, "/L")
    for name, value in inputs.items():
        attr = light.GetPrim().GetAttribute(f"inputs:{name}")
        attr.Set(Gf.Vec3f(*value) if isinstance(value, tuple) else value)
    return stage, path, light


@pytest.mark.parametrize("intensity, exposure, color", [
    (1.0, 0.0, (1, 1, 1)), (3.0, 0.0, (1, 1, 1)), (1.0, 2.0, (1, 1, 1)), (2.0, -1.5, (1, 1, 1)),
    (5.0, 0.0, (0.2, 0.5, 1.0)), (0.5, 1.0, (1.0, 0.0, 0.25))])
def test_25_radiance_color_intensity_exposure(usd_stage, intensity, exposure, color):
    stage, path, _ = _one_light(usd_stage, intensity=intensity, exposure=exposure, color=color)
    stage.Save()
    got = usd_scenes.load(path).lights[0].radiance
    want = [c * intensity * 2.0 ** exposure for c in color]
    np.testing.assert_allclose(got, want, rtol=1e-6)


@pytest.mark.parametrize("schema, sizes, area", [
    (UsdLux.RectLight, {"width": 2.0, "height": 3.0}, 2.0 * 3.0),
    (UsdLux.DiskLight, {"radius": 0.5}, math.pi * 0.25),
    (UsdLux.SphereLight, {"radius": 0.5}, 4 * math.pi * 0.25),
    (UsdLux.CylinderLight, {"radius": 0.5, "length": 2.0}, 2 * math.pi * 0.5 * 2.0)])
def test_26_normalize_divides_by_world_area(usd_stage, schema, sizes, area):
    stage, path, light = _one_light(usd_stage, schema, intensity=10.0, normalize=True, **sizes)
    light.AddScaleOp().Set(Gf.Vec3f(2, 2, 2))  # world area = 4 x local area
    stage.Save()
    got = usd_scenes.load(path).lights[0].radiance
    np.testing.assert_allclose(got, [10.0 / (4 * area)] * 3, rtol=1e-5)


def test_27_color_temperature(usd_stage):
    stage, path, light = _one_light(usd_stage, intensity=2.0, color=(0.5, 1.0, 1.0))
    light.CreateEnableColorTemperatureAttr(True)
    light.CreateColorTemperatureAttr(3000.0)
    stage.Save()
    got = np.asarray(usd_scenes.load(path).lights[0].radiance)
    bb = np.asarray(UsdLux.BlackbodyTemperatureAsRgb(3000.0))  # UsdLux's reference curve
    np.testing.assert_allclose(got, 2.0 * np.array([0.5, 1.0, 1.0]) * bb, rtol=1e-6)
    assert bb[0] > bb[1] > bb[2]  # 3000 K is warm


def test_28_color_temperature_ignored_when_disabled(usd_stage):
    stage, path, light = _one_light(usd_stage, intensity=2.0)
    light.CreateColorTemperatureAttr(3000.0)
    stage.Save()
    np.testing.assert_allclose(usd_scenes.load(path).lights[0].radiance, [2.0] * 3)


def test_29_scale_goes_into_sizes_and_xform_is_rigid(usd_stage):
    stage, path, light = _one_light(usd_stage, width=1.5, height=0.5)
    light.AddTranslateOp().Set(Gf.Vec3d(1, 2, 3))
    light.AddRotateXOp().Set(-90.0)
    light.AddScaleOp().Set(Gf.Vec3f(2, 3, 4))
    stage.Save()
    lt = usd_scenes.load(path).lights[0]
    assert (lt.width, lt.height) == pytest.approx((3.0, 1.5))
    np.testing.assert_allclose(lt.xform[:3, :3], rot_x(-90), atol=1e-6)
    np.testing.assert_allclose(lt.xform[:3, 3], [1, 2, 3], atol=1e-6)
    np.testing.assert_allclose(lt.xform[:3, :3] @ [0, 0, -1], [0, -1, 0], atol=1e-6)  # faces down


def test_30_mirrored_light_keeps_emitting_side(usd_stage):
    stage, path, light = _one_light(usd_stage)
    light.AddScaleOp().Set(Gf.Vec3f(1, 1, -1))  # flips the emitting side to world +Z
    stage.Save()
    x = usd_scenes.load(path).lights[0].xform[:3, :3].astype(np.float64)
    assert np.linalg.det(x) == pytest.approx(1.0, abs=1e-6)
    np.testing.assert_allclose(x @ [0, 0, -1], [0, 0, 1], atol=1e-6)


def test_31_non_uniform_disk_scale_warns(usd_stage):
    stage, path, light = _one_light(usd_stage, UsdLux.DiskLight, radius=1.0)
    light.AddScaleOp().Set(Gf.Vec3f(1, 4, 1))
    stage.Save()
    with pytest.warns(UserWarning, match="DiskLight"):
        lt = usd_scenes.load(path).lights[0]
    assert lt.radius == pytest.approx(2.0)  # area-preserving: sqrt(1 * 4)


def test_32_mesh_light_api(usd_stage):
    stage, path = usd_stage()
    q = add_quad(stage, "/Q", size=2.0)
    q.AddScaleOp().Set(Gf.Vec3f(3, 1, 1))  # world area 12
    UsdLux.MeshLightAPI.Apply(q.GetPrim())
    api = UsdLux.LightAPI(q.GetPrim())
    api.CreateIntensityAttr(6.0)
    api.CreateColorAttr(Gf.Vec3f(1, 0.5, 0.25))
    api.CreateNormalizeAttr(True)
    stage.Save()
    scene = usd_scenes.load(path)
    (mesh,), (light,) = scene.meshes, scene.lights
    assert light.kind == LightKind.MESH and light.mesh == 0 and mesh.light == 0
    np.testing.assert_allclose(light.radiance, np.array([1, 0.5, 0.25]) * 6.0 / 12.0, rtol=1e-5)


def test_33_emissive_material_makes_a_mesh_light(usd_stage):
    stage, path = usd_stage()
    add_quad(stage, "/Dark", material=add_preview_material(stage, "/M0"))
    add_quad(stage, "/Glow", material=add_preview_material(stage, "/M1",
                                                          emissiveColor=(2.0, 3.0, 4.0)))
    stage.Save()
    scene = usd_scenes.load(path)
    glow = next(m for m in scene.meshes if m.path == "/Glow")
    dark = next(m for m in scene.meshes if m.path == "/Dark")
    assert dark.light == -1 and glow.light >= 0
    light = scene.lights[glow.light]
    assert light.kind == LightKind.MESH and scene.meshes[light.mesh] is glow
    np.testing.assert_allclose(light.radiance, [2, 3, 4])


def _write_exr(path, img):
    import OpenEXR

    with OpenEXR.File({"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage},
                      {"RGB": img.astype(np.float32)}) as f:
        f.write(str(path))


def test_34_dome_texture_relative_to_layer(usd_stage, tmp_path):
    (tmp_path / "env").mkdir()
    img = np.random.default_rng(1).uniform(0, 2, (4, 8, 3)).astype(np.float32)
    img[0] = 5.0  # top row: the +Y pole
    _write_exr(tmp_path / "env" / "sky.exr", img)
    stage, path = usd_stage()
    dome = UsdLux.DomeLight.Define(stage, "/Dome")
    dome.CreateTextureFileAttr("./env/sky.exr")
    dome.CreateIntensityAttr(0.5)
    stage.Save()
    light = usd_scenes.load(path).lights[0]
    assert light.kind == LightKind.DOME
    np.testing.assert_allclose(light.texture, img, rtol=1e-6)  # row 0 = the file's first row
    np.testing.assert_allclose(light.radiance, [0.5] * 3)  # emitted = texel x radiance


def test_35_constant_dome(usd_stage):
    stage, path, _ = _one_light(usd_stage, UsdLux.DomeLight, color=(0.1, 0.2, 0.3), exposure=1.0)
    stage.Save()
    light = usd_scenes.load(path).lights[0]
    assert light.texture is None
    np.testing.assert_allclose(light.radiance, [0.2, 0.4, 0.6], rtol=1e-6)


def test_36_dome_1_pole_axis_z(usd_stage):
    stage, path = usd_stage(up="Z")
    UsdLux.DomeLight_1.Define(stage, "/Dome")  # poleAxis "scene" on a Z-up stage
    stage.Save()
    x = usd_scenes.load(path).lights[0].xform[:3, :3]
    np.testing.assert_allclose(x @ [0, 1, 0], [0, 0, 1], atol=1e-6)  # texture pole -> +Z


# ---------------------------------------------------------------- materials


def _material(usd_stage, shader_id="UsdPreviewSurface", **inputs):
    stage, path = usd_stage()
    add_quad(stage, "/Q", material=add_preview_material(stage, "/M", shader_id, **inputs))
    stage.Save()
    scene = usd_scenes.load(path)
    return scene.materials[scene.meshes[0].material]


def test_37_metallic_workflow(usd_stage):
    m = _material(usd_stage, diffuseColor=(0.8, 0.4, 0.2), metallic=0.25, ior=2.0, roughness=0.6)
    f0_dielectric = ((2.0 - 1) / (2.0 + 1)) ** 2
    base = np.array([0.8, 0.4, 0.2])
    np.testing.assert_allclose(m.f0, 0.75 * f0_dielectric + 0.25 * base, rtol=1e-6)
    np.testing.assert_allclose(m.diffuse, 0.75 * base, rtol=1e-6)
    assert m.alpha_x == pytest.approx(0.36) and m.alpha_y == pytest.approx(0.36)
    assert m.kind == MaterialKind.PREVIEW and not m.anisotropic


def test_38_preview_surface_defaults(usd_stage):
    m = _material(usd_stage)
    np.testing.assert_allclose(m.diffuse, [0.18] * 3, rtol=1e-6)
    np.testing.assert_allclose(m.f0, [0.04] * 3, rtol=1e-6)  # ior 1.5
    assert m.alpha_x == pytest.approx(0.25)  # roughness 0.5


def test_39_specular_workflow(usd_stage):
    m = _material(usd_stage, useSpecularWorkflow=1, specularColor=(0.9, 0.5, 0.1),
                  diffuseColor=(0.3, 0.3, 0.3), metallic=1.0)
    np.testing.assert_allclose(m.f0, [0.9, 0.5, 0.1], rtol=1e-6)
    np.testing.assert_allclose(m.diffuse, [0.3] * 3, rtol=1e-6)


@pytest.mark.parametrize("aniso", [0.0, 0.5, 0.8, 1.0])
def test_40_anisotropy_burley(usd_stage, aniso):
    m = _material(usd_stage, roughness=0.4, anisotropy=aniso)
    aspect = math.sqrt(1 - 0.9 * aniso)
    assert m.alpha_x == pytest.approx(min(0.16 / aspect, 1.0))
    assert m.alpha_y == pytest.approx(0.16 * aspect)
    assert m.anisotropic == (aniso > 0)


def test_41_alpha_override_and_clamp(usd_stage):
    m = _material(usd_stage, roughness=0.4, anisotropy=0.9, alphaX=0.3, alphaY=0.0)
    assert m.alpha_x == pytest.approx(0.3)
    assert m.alpha_y == pytest.approx(1e-4)  # clamped up
    m = _material(usd_stage, roughness=1.0, anisotropy=1.0)
    assert m.alpha_x == pytest.approx(1.0)  # 1/sqrt(0.1) clamped down


def test_42_hair_defaults_and_inputs(usd_stage):
    m = _material(usd_stage, "warp:hair")
    assert m.kind == MaterialKind.HAIR
    # pbrt-v4 HairMaterial defaults
    assert m.hair == {"eumelanin": 1.3, "pheomelanin": 0.0, "sigma_a": None, "beta_m": 0.3,
                      "beta_n": 0.3, "alpha": 2.0, "eta": 1.55}
    m = _material(usd_stage, "warp:hair", eumelanin=0.2, beta_m=0.1, alpha=3.0,
                  sigma_a=(0.5, 1.0, 2.0))
    assert m.hair["eumelanin"] == pytest.approx(0.2) and m.hair["beta_m"] == pytest.approx(0.1)
    assert m.hair["alpha"] == pytest.approx(3.0)
    assert m.hair["sigma_a"] == pytest.approx((0.5, 1.0, 2.0))


def test_43_material_shared_once(usd_stage):
    stage, path = usd_stage()
    mat = add_preview_material(stage, "/M", diffuseColor=(0.1, 0.2, 0.3))
    add_quad(stage, "/A", material=mat)
    add_quad(stage, "/B", material=mat)
    add_quad(stage, "/C")
    stage.Save()
    scene = usd_scenes.load(path)
    ids = {m.path: m.material for m in scene.meshes}
    assert len(scene.materials) == 1 and ids == {"/A": 0, "/B": 0, "/C": -1}


def test_44_geom_subset_materials_split_the_mesh(usd_stage):
    stage, path = usd_stage()
    m = add_polygons(stage)
    red = add_preview_material(stage, "/Red", diffuseColor=(1.0, 0.0, 0.0))
    blue = add_preview_material(stage, "/Blue", diffuseColor=(0.0, 0.0, 1.0))
    UsdShade.MaterialBindingAPI.Apply(m.GetPrim()).Bind(red)
    subset = UsdShade.MaterialBindingAPI(m).CreateMaterialBindSubset("tri", Vt.IntArray([2]))
    UsdShade.MaterialBindingAPI.Apply(subset.GetPrim()).Bind(blue)
    stage.Save()
    scene = load_quiet(path)
    by_colour = {scene.materials[x.material].diffuse: len(x.triangles) for x in scene.meshes}
    assert by_colour == {(1.0, 0.0, 0.0): 5, (0.0, 0.0, 1.0): 1}
