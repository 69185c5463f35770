"""Hair grown at load time from a GenerativeProcedural recipe (usd_scenes/load_procedural.py)."""

from __future__ import annotations

import numpy as np
import pytest

import usd_scenes
from usd_scenes.errors import SceneError
from warp_hair.bundled_scenes import DATA
from warp_hair.generate import hair_on_sphere


def _recipe(usd_stage, system="warpPbrHair", **args):
    from pxr import Gf, Sdf, UsdGeom, UsdProc, UsdShade

    stage, path = usd_stage()
    proc = UsdProc.GenerativeProcedural.Define(stage, "/World/Hair")
    proc.CreateProceduralSystemAttr(system)
    proc.AddTranslateOp().Set(Gf.Vec3d(1.0, 2.0, 3.0))
    proc.AddScaleOp().Set(Gf.Vec3f(2.0, 2.0, 2.0))
    kinds = {int: Sdf.ValueTypeNames.Int, str: Sdf.ValueTypeNames.Token, float: Sdf.ValueTypeNames.Float}
    for name, value in args.items():
        proc.GetPrim().CreateAttribute(f"primvars:warpPbr:{name}", kinds[type(value)]).Set(value)
    mat = UsdShade.Material.Define(stage, "/World/Looks/Hair")
    sh = UsdShade.Shader.Define(stage, "/World/Looks/Hair/Shader")
    sh.CreateIdAttr("warp:hair")
    mat.CreateSurfaceOutput().ConnectToSource(sh.ConnectableAPI(), "surface")
    UsdShade.MaterialBindingAPI.Apply(proc.GetPrim()).Bind(mat)
    UsdGeom.Camera.Define(stage, "/World/Camera").AddTranslateOp().Set(Gf.Vec3d(0, 0, 10))
    stage.Save()
    return path


def test01_recipe_grows_the_generator_strands_in_world_space(usd_stage):
    path = _recipe(usd_stage, strands=30, style="curly", seed=3, points=6, length=0.5)
    scene = usd_scenes.load(path)
    (c,) = scene.curves
    ref = hair_on_sphere(30, style="curly", seed=3, points=6, length=0.5)
    assert np.allclose(c.points, 2.0 * ref.points + np.array([1.0, 2.0, 3.0]), atol=1e-5)
    assert np.allclose(c.widths, 2.0 * ref.widths) and np.array_equal(c.vertex_counts, ref.vertex_counts)
    assert (c.curve_type, c.basis, c.wrap, c.path) == ("cubic", "catmullRom", "pinned", "/World/Hair")
    assert scene.materials[c.material].hair is not None and scene.skipped == []


@pytest.mark.parametrize("args, attribute, words", [
    ({}, "strands", "not authored"),
    ({"strands": 0}, "strands", "0 is not"),
    ({"strands": 10, "style": "wavy"}, "style", "'wavy' is not"),
    ({"strands": 10, "points": 3}, "points", "3 is not"),
    ({"strands": 10, "headRadius": float("nan")}, "headRadius", "nan is not"),
    ({"strands": 10, "widthTip": -1.0}, "widthTip", "-1.0 is not"),
])
def test02_bad_recipe_names_file_prim_and_attribute(usd_stage, args, attribute, words):
    path = _recipe(usd_stage, **args)
    with pytest.raises(SceneError) as e:
        usd_scenes.load(path)
    assert (e.value.file, e.value.prim, e.value.attribute) == (path, "/World/Hair", f"primvars:warpPbr:{attribute}")
    assert words in e.value.message


def test03_foreign_procedural_is_reported_as_skipped(usd_stage):
    path = _recipe(usd_stage, system="someoneElse", strands=10)
    with pytest.warns(UserWarning, match="GenerativeProcedural"):
        scene = usd_scenes.load(path)
    assert scene.curves == [] and len(scene.skipped) == 1 and "/World/Hair" in scene.skipped[0]


@pytest.mark.parametrize("name, style, points", [("hair_dense", "straight", 8), ("hair_dense_curly", "curly", 24)])
def test04_bundled_dense_scenes_are_hair_small_with_50k_blond_strands(name, style, points):
    scene, small = usd_scenes.load(f"{DATA}/{name}.usda"), usd_scenes.load(f"{DATA}/hair_small.usda")
    (c,) = scene.curves
    ref = hair_on_sphere(50000, style=style, points=points, seed=0)
    assert np.array_equal(c.points, ref.points) and np.array_equal(c.widths, ref.widths)
    hair = scene.materials[c.material].hair
    assert np.isclose(hair["eumelanin"], 0.05) and np.isclose(hair["pheomelanin"], 0.05)
    assert np.array_equal(scene.camera.xform, small.camera.xform) and len(scene.lights) == len(small.lights)
