"""usd_scenes.load: bad input, round trips of authored values, bundled scenes.

Each test authors a small stage with pxr, loads it and checks one property against a value
computed here independently (numpy matrices, the UsdLux / UsdPreviewSurface formulas).
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from conftest import add_preview_material, add_quad

pxr = pytest.importorskip("pxr")
from pxr import Gf, Sdf, UsdGeom, UsdLux, UsdRender, UsdShade, Vt  # noqa: E402

import usd_scenes  # noqa: E402
from usd_scenes.errors import SceneError  # noqa: E402
from usd_scenes.scene import LightKind, MaterialKind  # noqa: E402


def load_quiet(path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return usd_scenes.load(path)


def rot_x(deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def assert_located(err: SceneError, file: str, prim: str, attribute: str) -> None:
    assert err.file.endswith(file.split("/")[-1]) and err.prim == prim
    assert err.attribute == attribute
    text = str(err)
    assert file.split("/")[-1] in text and prim in text and attribute in text


# ---------------------------------------------------------------- bad input


def test_01_missing_file(tmp_path):
    path = str(tmp_path / "nope.usda")
    with pytest.raises(SceneError) as e:
        usd_scenes.load(path)
    assert_located(e.value, path, "/", "-")
    assert isinstance(e.value, ValueError)


def test_02_broken_layer(tmp_path):
    path = tmp_path / "broken.usda"
    path.write_text('#usda 1.0\ndef Xform "A" {\n  double3 xformOp:translate = (1, 2\n')
    with pytest.raises(SceneError) as e:
        usd_scenes.load(str(path))
    assert_located(e.value, str(path), "/", "-")


def test_03_index_out_of_range(usd_stage):
    stage, path = usd_stage()
    add_quad(stage, "/Q").CreateFaceVertexIndicesAttr([0, 1, 2, 7])
    stage.Save()
    with pytest.raises(SceneError) as e:
        usd_scenes.load(path)
    assert_located(e.value, path, "/Q", "faceVertexIndices")
    assert "7" in str(e.value)


def test_04_face_counts_do_not_sum(usd_stage):
    stage, path = usd_stage()
    add_quad(stage, "/Q").CreateFaceVertexCountsAttr([3, 3])
    stage.Save()
    with pytest.raises(SceneError) as e:
        usd_scenes.load(path)
    assert_located(e.value, path, "/Q", "faceVertexCounts")


@pytest.mark.parametrize("bad", [float("nan"), float("inf")])
def test_05_non_finite_points(usd_stage, bad):
    stage, path = usd_stage()
    add_quad(stage, "/Q").CreatePointsAttr([(0, 0, 0), (1, 0, 0), (1, bad, 1), (0, 0, 1)])
    stage.Save()
    with pytest.raises(SceneError) as e:
        usd_scenes.load(path)
    assert_located(e.value, path, "/Q", "points")


@pytest.mark.parametrize("schema, attr", [
    (UsdLux.RectLight, "inputs:width"), (UsdLux.RectLight, "inputs:height"),
    (UsdLux.DiskLight, "inputs:radius"), (UsdLux.SphereLight, "inputs:radius"),
    (UsdLux.CylinderLight, "inputs:length"), (UsdLux.CylinderLight, "inputs:radius")])
def test_06_negative_light_size(usd_stage, schema, attr):
    stage, path = usd_stage()
    light = schema.Define(stage, "/L")
    light.GetPrim().CreateAttribute(attr, Sdf.ValueTypeNames.Float).Set(-1.0)
    stage.Save()
    with pytest.raises(SceneError) as e:
        usd_scenes.load(path)
    assert_located(e.value, path, "/L", attr)


def test_07_unknown_shader(usd_stage):
    stage, path = usd_stage()
    mat = add_preview_material(stage, "/M", shader_id="MyFancySurface")
    add_quad(stage, "/Q", material=mat)
    stage.Save()
    with pytest.raises(SceneError) as e:
        usd_scenes.load(path)
    assert_located(e.value, path, "/M/Surface", "info:id")
    assert "MyFancySurface" in str(e.value)


def test_08_missing_dome_texture(usd_stage):
    stage, path = usd_stage()
    UsdLux.DomeLight.Define(stage, "/Dome").CreateTextureFileAttr("missing_env.exr")
    stage.Save()
    with pytest.raises(SceneError) as e:
        usd_scenes.load(path)
    assert_located(e.value, path, "/Dome", "inputs:texture:file")


def test_09_negative_roughness(usd_stage):
    stage, path = usd_stage()
    add_quad(stage, "/Q", material=add_preview_material(stage, "/M", roughness=-0.5))
    stage.Save()
    with pytest.raises(SceneError) as e:
        usd_scenes.load(path)
    assert_located(e.value, path, "/M/Surface", "inputs:roughness")


# ---------------------------------------------------------------- unsupported prims


def test_10_unsupported_prims_warned_once_and_listed(usd_stage):
    stage, path = usd_stage()
    add_quad(stage, "/Q")
    UsdGeom.Cube.Define(stage, "/Cube")
    UsdGeom.Sphere.Define(stage, "/Ball")
    UsdGeom.Points.Define(stage, "/Pts")
    UsdLux.PortalLight.Define(stage, "/Portal")
    UsdLux.DistantLight.Define(stage, "/Sun")
    stage.Save()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        scene = usd_scenes.load(path)
    mine = [w for w in caught if "skipped" in str(w.message)]
    assert len(mine) == 1
    for p in ("/Cube", "/Ball", "/Pts", "/Portal", "/Sun"):
        assert p in str(mine[0].message)
        assert any(s.startswith(p + " ") for s in scene.skipped)
    assert len(scene.meshes) == 1 and scene.lights == []


def test_11_supported_stage_gives_no_warning(usd_stage):
    stage, path = usd_stage()
    add_quad(stage, "/Q")
    UsdLux.RectLight.Define(stage, "/L")
    stage.Save()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        scene = usd_scenes.load(path)
    assert scene.skipped == []


# ---------------------------------------------------------------- transforms


def test_12_nested_transforms(usd_stage):
    stage, path = usd_stage()
    parent = UsdGeom.Xform.Define(stage, "/P")
    parent.AddTranslateOp().Set(Gf.Vec3d(1, 2, 3))
    parent.AddRotateYOp().Set(90.0)
    child = UsdGeom.Xform.Define(stage, "/P/C")
    child.AddScaleOp().Set(Gf.Vec3f(2, 2, 2))
    add_quad(stage, "/P/C/Q")
    stage.Save()
    mesh = usd_scenes.load(path).meshes[0]
    local = np.array([[-0.5, 0, 0.5], [0.5, 0, 0.5], [0.5, 0, -0.5], [-0.5, 0, -0.5]])
    # p_w = T(1,2,3) Ry(90) S(2) p
    expect = (rot_y(90) @ (2.0 * local).T).T + [1, 2, 3]
    np.testing.assert_allclose(np.sort(mesh.points, 0), np.sort(expect, 0), atol=1e-5)


def test_13_time_sampled_op_uses_start_time_code(usd_stage):
    stage, path = usd_stage()
    stage.SetStartTimeCode(5)
    stage.SetEndTimeCode(10)
    xf = UsdGeom.Xform.Define(stage, "/P")
    op = xf.AddTranslateOp()
    op.Set(Gf.Vec3d(0, 0, 0), 0.0)
    op.Set(Gf.Vec3d(10, 0, 0), 10.0)  # linear: x = 5 at the start time code
    add_quad(stage, "/P/Q")
    stage.Save()
    pts = usd_scenes.load(path).meshes[0].points
    assert pts[:, 0].mean() == pytest.approx(5.0, abs=1e-5)


def test_14_time_samples_without_range_use_first_sample(usd_stage):
    stage, path = usd_stage()
    op = UsdGeom.Xform.Define(stage, "/P").AddTranslateOp()
    op.Set(Gf.Vec3d(0, 3, 0), 2.0)
    op.Set(Gf.Vec3d(0, 9, 0), 4.0)
    add_quad(stage, "/P/Q")
    stage.Save()
    assert usd_scenes.load(path).meshes[0].points[:, 1].mean() == pytest.approx(3.0)


def test_15_default_value_wins_over_samples(usd_stage):
    stage, path = usd_stage()
    op = UsdGeom.Xform.Define(stage, "/P").AddTranslateOp()
    op.Set(Gf.Vec3d(0, 0, 7))
    op.Set(Gf.Vec3d(0, 0, -7), 1.0)
    add_quad(stage, "/P/Q")
    stage.Save()
    assert usd_scenes.load(path).meshes[0].points[:, 2].mean() == pytest.approx(7.0)


def test_16_reset_xform_stack(usd_stage):
    stage, path = usd_stage()
    UsdGeom.Xform.Define(stage, "/P").AddTranslateOp().Set(Gf.Vec3d(100, 0, 0))
    q = add_quad(stage, "/P/Q")
    q.SetResetXformStack(True)
    q.AddTranslateOp().Set(Gf.Vec3d(0, 1, 0))
    stage.Save()
    pts = usd_scenes.load(path).meshes[0].points
    np.testing.assert_allclose(pts.mean(0), [0, 1, 0], atol=1e-6)


def test_17_normals_use_inverse_transpose(usd_stage):
    stage, path = usd_stage()
    # A 45-degree slope y = x, normal (-1, 1, 0)/sqrt2, scaled by 2 along X: the slope
    # becomes y = x/2, whose normal is (-1, 2, 0)/sqrt5 (not the scaled vector (-2, 1, 0)).
    m = UsdGeom.Mesh.Define(stage, "/S")
    m.CreatePointsAttr([(0, 0, 0), (1, 1, 0), (1, 1, -1)])
    m.CreateFaceVertexCountsAttr([3])
    m.CreateFaceVertexIndicesAttr([0, 1, 2])
    m.CreateNormalsAttr([(-1, 1, 0)] * 3)
    m.SetNormalsInterpolation("vertex")
    m.AddScaleOp().Set(Gf.Vec3f(2, 1, 1))
    stage.Save()
    n = usd_scenes.load(path).meshes[0].normals
    np.testing.assert_allclose(n.reshape(-1, 3), np.tile([-1, 2, 0], (3, 1)) / math.sqrt(5),
                               atol=1e-6)


def test_18_tangents_follow_the_surface(usd_stage):
    stage, path = usd_stage()
    q = add_quad(stage, "/Q")
    pv = UsdGeom.PrimvarsAPI(q).CreatePrimvar("tangents", Sdf.ValueTypeNames.Vector3fArray,
                                              "constant")
    pv.Set([(1, 0, 1)])
    q.AddScaleOp().Set(Gf.Vec3f(1, 1, 3))
    stage.Save()
    t = usd_scenes.load(path).meshes[0].tangents
    # Tangents are surface directions: they map by the linear part, (1, 0, 3)/sqrt10.
    np.testing.assert_allclose(t.reshape(-1, 3), np.tile([1, 0, 3], (6, 1)) / math.sqrt(10),
                               atol=1e-6)


# ---------------------------------------------------------------- topology and primvars


def _polygons(stage):
    """A pentagon, a quad and a triangle sharing no vertices."""
    m = UsdGeom.Mesh.Define(stage, "/M")
    pent = [(math.cos(a), 0, -math.sin(a)) for a in np.linspace(0, 2 * math.pi, 6)[:5]]
    quad = [(3, 0, 0), (4, 0, 0), (4, 0, -1), (3, 0, -1)]
    tri = [(6, 0, 0), (7, 0, 0), (6, 0, -1)]
    m.CreatePointsAttr(pent + quad + tri)
    m.CreateFaceVertexCountsAttr([5, 4, 3])
    m.CreateFaceVertexIndicesAttr(list(range(12)))
    return m


def test_19_triangulation_covers_every_face(usd_stage):
    stage, path = usd_stage()
    _polygons(stage)
    stage.Save()
    mesh = usd_scenes.load(path).meshes[0]
    assert mesh.triangles.shape == (3 + 2 + 1, 3) and mesh.triangles.dtype == np.int32
    p = mesh.points[mesh.triangles].astype(np.float64)
    cross = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    pent_area = 2.5 * math.sin(2 * math.pi / 5)  # regular pentagon of circumradius 1
    assert 0.5 * np.linalg.norm(cross, axis=1).sum() == pytest.approx(pent_area + 1 + 0.5, rel=1e-5)
    assert np.all(cross[:, 1] > 0)  # right-handed, counter-clockwise from +Y: faces +Y


def test_20_left_handed_reverses_winding(usd_stage):
    stage, path = usd_stage()
    _polygons(stage).CreateOrientationAttr("leftHanded")
    stage.Save()
    mesh = usd_scenes.load(path).meshes[0]
    p = mesh.points[mesh.triangles].astype(np.float64)
    assert np.all(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])[:, 1] < 0)


def test_21_mirror_transform_keeps_front_side(usd_stage):
    stage, path = usd_stage()
    _polygons(stage).AddScaleOp().Set(Gf.Vec3f(-1, 1, 1))
    stage.Save()
    mesh = usd_scenes.load(path).meshes[0]
    p = mesh.points[mesh.triangles].astype(np.float64)
    assert np.all(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])[:, 1] > 0)


def _corner_points(mesh):
    return mesh.points[mesh.triangles]


@pytest.mark.parametrize("interp", ["vertex", "faceVarying", "uniform", "constant"])
def test_22_primvar_interpolations(usd_stage, interp):
    stage, path = usd_stage()
    m = _polygons(stage)
    n_faces, counts = 3, [5, 4, 3]
    n_values = {"vertex": 12, "faceVarying": 12, "uniform": n_faces, "constant": 1}[interp]
    values = [(float(i), 0.0) for i in range(n_values)]
    pv = UsdGeom.PrimvarsAPI(m).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray, interp)
    pv.Set(values)
    stage.Save()
    mesh = usd_scenes.load(path).meshes[0]
    # Here point i is face-vertex i, so the expected value of a corner is known from its point.
    point_id = {tuple(np.round(p, 5)): i for i, p in enumerate(np.asarray(
        m.GetPointsAttr().Get(), dtype=np.float32))}
    face_of = np.repeat(np.arange(n_faces), counts)
    for t in range(len(mesh.triangles)):
        for c in range(3):
            i = point_id[tuple(np.round(_corner_points(mesh)[t, c], 5))]
            want = {"vertex": i, "faceVarying": i, "uniform": face_of[i], "constant": 0}[interp]
            assert mesh.uvs[t, c, 0] == want


def test_23_indexed_primvar(usd_stage):
    stage, path = usd_stage()
    q = add_quad(stage, "/Q")
    pv = UsdGeom.PrimvarsAPI(q).CreatePrimvar("normals", Sdf.ValueTypeNames.Normal3fArray,
                                              "faceVarying")
    pv.Set([(0, 1, 0), (0, 0, 1)])
    pv.SetIndices(Vt.IntArray([1, 0, 0, 1]))
    stage.Save()
    mesh = usd_scenes.load(path).meshes[0]
    # fan (0,1,2), (0,2,3): corners 0,1,2 -> idx 1,0,0; corners 0,2,3 -> idx 1,0,1
    want = np.array([[[0, 0, 1], [0, 1, 0], [0, 1, 0]], [[0, 0, 1], [0, 1, 0], [0, 0, 1]]])
    np.testing.assert_allclose(mesh.normals, want, atol=1e-6)


def test_24_primvar_too_short_is_an_error(usd_stage):
    stage, path = usd_stage()
    q = add_quad(stage, "/Q")
    UsdGeom.PrimvarsAPI(q).CreatePrimvar("normals", Sdf.ValueTypeNames.Normal3fArray,
                                         "faceVarying").Set([(0, 1, 0)] * 3)
    stage.Save()
    with pytest.raises(SceneError) as e:
        usd_scenes.load(path)
    assert_located(e.value, path, "/Q", "primvars:normals")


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
    m = _polygons(stage)
    red = add_preview_material(stage, "/Red", diffuseColor=(1.0, 0.0, 0.0))
    blue = add_preview_material(stage, "/Blue", diffuseColor=(0.0, 0.0, 1.0))
    UsdShade.MaterialBindingAPI.Apply(m.GetPrim()).Bind(red)
    subset = UsdShade.MaterialBindingAPI(m).CreateMaterialBindSubset("tri", Vt.IntArray([2]))
    UsdShade.MaterialBindingAPI.Apply(subset.GetPrim()).Bind(blue)
    stage.Save()
    scene = load_quiet(path)
    by_colour = {scene.materials[x.material].diffuse: len(x.triangles) for x in scene.meshes}
    assert by_colour == {(1.0, 0.0, 0.0): 5, (0.0, 0.0, 1.0): 1}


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
    stage.Save()
    with pytest.raises(SceneError) as e:
        usd_scenes.load(path)
    assert_located(e.value, path, "/Hair", "curveVertexCounts")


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
    stage.Save()
    with pytest.raises(SceneError) as e:
        usd_scenes.load(path)
    assert_located(e.value, path, "/A", "references/sublayers")


def test_62_usdc_round_trip(usd_stage, tmp_path):
    stage, _ = usd_stage()
    add_quad(stage, "/Q", size=3.0)
    path = str(tmp_path / "binary.usdc")
    stage.GetRootLayer().Export(path)
    mesh = usd_scenes.load(path).meshes[0]
    assert mesh.points[:, 0].max() == pytest.approx(1.5) and len(mesh.triangles) == 2
