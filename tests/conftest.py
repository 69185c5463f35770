"""Shared test helpers: small USD stages authored with pxr into tmp_path."""

from __future__ import annotations

import itertools
import math
import warnings

import numpy as np

import pytest
import warp as wp

_counter = itertools.count()

# Device parameter of tests that also run on CUDA where a GPU exists; elsewhere those cases skip.
DEVICES = ["cpu", pytest.param("cuda:0", marks=[pytest.mark.cuda, pytest.mark.skipif(not wp.is_cuda_available(), reason="no CUDA device")])]


@pytest.fixture
def usd_stage(tmp_path):
    """Return make(up='Y') -> (stage, path); author prims, then call stage.Save()."""
    from pxr import Usd, UsdGeom

    def make(up: str = "Y", mpu: float = 1.0):
        path = tmp_path / f"stage_{next(_counter)}.usda"
        stage = Usd.Stage.CreateNew(str(path))
        UsdGeom.SetStageUpAxis(stage, up)
        UsdGeom.SetStageMetersPerUnit(stage, mpu)
        return stage, str(path)

    return make


def add_quad(stage, path: str, size: float = 1.0, material=None):
    """A size x size quad in the XZ plane (normal +Y), as one 4-sided face."""
    from pxr import Gf, UsdGeom, UsdShade

    h = size / 2
    mesh = UsdGeom.Mesh.Define(stage, path)
    mesh.CreatePointsAttr([Gf.Vec3f(-h, 0, h), Gf.Vec3f(h, 0, h), Gf.Vec3f(h, 0, -h),
                           Gf.Vec3f(-h, 0, -h)])
    mesh.CreateFaceVertexCountsAttr([4])
    mesh.CreateFaceVertexIndicesAttr([0, 1, 2, 3])
    if material is not None:
        UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim()).Bind(material)
    return mesh


def add_preview_material(stage, path: str, shader_id: str = "UsdPreviewSurface", **inputs):
    """A Material whose surface is one shader with the given float / color3f inputs."""
    from pxr import Gf, Sdf, UsdShade

    mat = UsdShade.Material.Define(stage, path)
    sh = UsdShade.Shader.Define(stage, f"{path}/Surface")
    sh.CreateIdAttr(shader_id)
    for name, value in inputs.items():
        if isinstance(value, tuple):
            sh.CreateInput(name, Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(*value))
        elif isinstance(value, int) and not isinstance(value, bool):
            sh.CreateInput(name, Sdf.ValueTypeNames.Int).Set(value)
        else:
            sh.CreateInput(name, Sdf.ValueTypeNames.Float).Set(float(value))
    mat.CreateSurfaceOutput().ConnectToSource(sh.ConnectableAPI(), "surface")
    return mat


def load_quiet(path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        import usd_scenes

        return usd_scenes.load(path)


def rot_x(deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def assert_located(err, file: str, prim: str, attribute: str) -> None:
    assert err.file.endswith(file.split("/")[-1]) and err.prim == prim
    assert err.attribute == attribute
    text = str(err)
    assert file.split("/")[-1] in text and prim in text and attribute in text


def assert_load_fails(stage, path: str, prim: str, attribute: str):
    """Save `stage`, load `path`: it must raise a SceneError located at (file, prim, attribute)."""
    import usd_scenes
    from usd_scenes.errors import SceneError

    stage.Save()
    with pytest.raises(SceneError) as e:
        usd_scenes.load(path)
    assert_located(e.value, path, prim, attribute)
    return e.value


def add_polygons(stage):
    """A pentagon, a quad and a triangle sharing no vertices."""
    from pxr import UsdGeom

    m = UsdGeom.Mesh.Define(stage, "/M")
    pent = [(math.cos(a), 0, -math.sin(a)) for a in np.linspace(0, 2 * math.pi, 6)[:5]]
    quad = [(3, 0, 0), (4, 0, 0), (4, 0, -1), (3, 0, -1)]
    tri = [(6, 0, 0), (7, 0, 0), (6, 0, -1)]
    m.CreatePointsAttr(pent + quad + tri)
    m.CreateFaceVertexCountsAttr([5, 4, 3])
    m.CreateFaceVertexIndicesAttr(list(range(12)))
    return m
