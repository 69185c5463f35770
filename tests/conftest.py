"""Shared test helpers: small USD stages authored with pxr into tmp_path."""

from __future__ import annotations

import itertools

import pytest

_counter = itertools.count()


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
