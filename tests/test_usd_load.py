"""usd_scenes.load: bad input, unsupported prims, transforms, topology and primvars.

Each test authors a small stage with pxr, loads it and checks one property against a value
computed here independently (numpy matrices, the UsdLux / UsdPreviewSurface formulas).
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from conftest import add_preview_material, add_polygons, add_quad, assert_load_fails, assert_located, rot_y

pxr = pytest.importorskip("pxr")
from pxr import Gf, Sdf, UsdGeom, UsdLux, Vt  # noqa: E402

import usd_scenes  # noqa: E402
from usd_scenes.errors import SceneError  # noqa: E402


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
    err = assert_load_fails(stage, path, "/Q", "faceVertexIndices")
    assert "7" in str(err)


def test_04_face_counts_do_not_sum(usd_stage):
    stage, path = usd_stage()
    add_quad(stage, "/Q").CreateFaceVertexCountsAttr([3, 3])
    assert_load_fails(stage, path, "/Q", "faceVertexCounts")


@pytest.mark.parametrize("bad", [float("nan"), float("inf")])
def test_05_non_finite_points(usd_stage, bad):
    stage, path = usd_stage()
    add_quad(stage, "/Q").CreatePointsAttr([(0, 0, 0), (1, 0, 0), (1, bad, 1), (0, 0, 1)])
    assert_load_fails(stage, path, "/Q", "points")


@pytest.mark.parametrize("schema, attr", [
    (UsdLux.RectLight, "inputs:width"), (UsdLux.RectLight, "inputs:height"),
    (UsdLux.DiskLight, "inputs:radius"), (UsdLux.SphereLight, "inputs:radius"),
    (UsdLux.CylinderLight, "inputs:length"), (UsdLux.CylinderLight, "inputs:radius")])
def test_06_negative_light_size(usd_stage, schema, attr):
    stage, path = usd_stage()
    light = schema.Define(stage, "/L")
    light.GetPrim().CreateAttribute(attr, Sdf.ValueTypeNames.Float).Set(-1.0)
    assert_load_fails(stage, path, "/L", attr)


def test_07_unknown_shader(usd_stage):
    stage, path = usd_stage()
    mat = add_preview_material(stage, "/M", shader_id="MyFancySurface")
    add_quad(stage, "/Q", material=mat)
    err = assert_load_fails(stage, path, "/M/Surface", "info:id")
    assert "MyFancySurface" in str(err)


def test_08_missing_dome_texture(usd_stage):
    stage, path = usd_stage()
    UsdLux.DomeLight.Define(stage, "/Dome").CreateTextureFileAttr("missing_env.exr")
    assert_load_fails(stage, path, "/Dome", "inputs:texture:file")


def test_09_negative_roughness(usd_stage):
    stage, path = usd_stage()
    add_quad(stage, "/Q", material=add_preview_material(stage, "/M", roughness=-0.5))
    assert_load_fails(stage, path, "/M/Surface", "inputs:roughness")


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


def test_19_triangulation_covers_every_face(usd_stage):
    stage, path = usd_stage()
    add_polygons(stage)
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
    add_polygons(stage).CreateOrientationAttr("leftHanded")
    stage.Save()
    mesh = usd_scenes.load(path).meshes[0]
    p = mesh.points[mesh.triangles].astype(np.float64)
    assert np.all(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])[:, 1] < 0)


def test_21_mirror_transform_keeps_front_side(usd_stage):
    stage, path = usd_stage()
    add_polygons(stage).AddScaleOp().Set(Gf.Vec3f(-1, 1, 1))
    stage.Save()
    mesh = usd_scenes.load(path).meshes[0]
    p = mesh.points[mesh.triangles].astype(np.float64)
    assert np.all(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])[:, 1] > 0)


def _corner_points(mesh):
    return mesh.points[mesh.triangles]


@pytest.mark.parametrize("interp", ["vertex", "faceVarying", "uniform", "constant"])
def test_22_primvar_interpolations(usd_stage, interp):
    stage, path = usd_stage()
    m = add_polygons(stage)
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
    assert_load_fails(stage, path, "/Q", "primvars:normals")
