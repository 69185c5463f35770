"""Regenerate the bundled hair scenes in usd_scenes/data (each well under 2 MB):

  hair_small.usda    500 straight strands on a head, rect key light + dim constant dome
  hair_medium.usda   3000 straight strands, same lights
  hair_curly.usda    400 curly strands, same lights
  hair_dense.usda    50,000 straight blond strands (melanin 0.05 / 0.05), hair_small's head,
                     camera and lights: the dense hair the neural method is for, stored as a
                     GenerativeProcedural recipe (usd_scenes/load_procedural.py), not as points
  hair_dense_curly.usda  the same with 50,000 curly strands
  hair_furnace.usda  1000 straight strands with sigma_a = 0 on a white Lambertian head
                     (diffuse 1, ior 1 so F0 = 0) under a constant dome of radiance 1:
                     every pixel must converge to 1 (energy conservation of the whole path)

    python -m warp_hair.bundled_scenes [OUTDIR]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from .generate import hair_on_sphere, write_hair_usd

DATA = Path(__file__).resolve().parent.parent / "usd_scenes" / "data"


def load_bundled(name: str, width_scale: float = 1.0):
    """The bundled scene usd_scenes/data/<name>.usda, its fibres `width_scale` times thicker (tests
    and benchmarks: more hair pixels in a tiny image, and more multiple scattering)."""
    import usd_scenes  # pxr, only when a scene is read

    scene = usd_scenes.load(str(DATA / f"{name}.usda"))
    for c in scene.curves:
        c.widths = (c.widths * width_scale).astype(np.float32)
    return scene


def _add_key_light(path: Path, intensity: float = 12.0) -> None:
    from pxr import Gf, Usd, UsdLux

    stage = Usd.Stage.Open(str(path))
    light = UsdLux.RectLight.Define(stage, "/World/Key")
    light.CreateWidthAttr(1.5)
    light.CreateHeightAttr(1.5)
    light.CreateIntensityAttr(intensity)
    xf = light.AddTransformOp()  # local -Z (emission) pointing from (2, 3, 3) at the head
    m = Gf.Matrix4d().SetLookAt(Gf.Vec3d(2, 3, 3), Gf.Vec3d(0, 0.3, 0), Gf.Vec3d(0, 1, 0)).GetInverse()
    xf.Set(m)
    stage.GetRootLayer().Save()


def _whiten_head(path: Path) -> None:
    from pxr import Gf, Sdf, Usd, UsdShade

    stage = Usd.Stage.Open(str(path))
    sh = UsdShade.Shader(stage.GetPrimAtPath("/World/Looks/Skin/Shader"))
    sh.GetInput("diffuseColor").Set(Gf.Vec3f(1.0, 1.0, 1.0))
    sh.CreateInput("ior", Sdf.ValueTypeNames.Float).Set(1.0)
    stage.GetRootLayer().Save()


def _write_dense(small: Path, path: Path, style: str, strands: int = 50000) -> None:
    """hair_small with its strands replaced by a hair recipe and its hair made blond."""
    from pxr import Sdf, Usd, UsdProc, UsdShade

    Usd.Stage.Open(str(small)).Export(str(path))
    stage = Usd.Stage.Open(str(path))
    stage.RemovePrim("/World/Hair")
    proc = UsdProc.GenerativeProcedural.Define(stage, "/World/Hair")
    proc.CreateProceduralSystemAttr("warpPbrHair")
    prim = proc.GetPrim()
    for name, kind, value in [("strands", Sdf.ValueTypeNames.Int, strands), ("style", Sdf.ValueTypeNames.Token, style),
                              ("seed", Sdf.ValueTypeNames.Int, 0)]:
        prim.CreateAttribute(f"primvars:warpPbr:{name}", kind).Set(value)
    mat = UsdShade.Material(stage.GetPrimAtPath("/World/Looks/Hair"))
    UsdShade.MaterialBindingAPI.Apply(prim).Bind(mat)
    sh = UsdShade.Shader(stage.GetPrimAtPath("/World/Looks/Hair/Shader"))
    for name in ("eumelanin", "pheomelanin"):
        sh.GetInput(name).Set(0.05)
    stage.GetRootLayer().Save()


def write_all(out: Path = DATA) -> list[Path]:
    out = Path(out)
    lit = [("hair_small", 500, "straight", 0), ("hair_medium", 3000, "straight", 1), ("hair_curly", 400, "curly", 2)]
    paths = []
    for name, n, style, seed in lit:
        p = out / f"{name}.usda"
        curves = hair_on_sphere(n, style=style, seed=seed, points=24 if style == "curly" else 8)
        write_hair_usd(str(p), curves, hair_inputs={"eumelanin": 0.3, "pheomelanin": 0.2}, dome_radiance=0.3)
        _add_key_light(p)
        paths.append(p)
    for name, style in [("hair_dense", "straight"), ("hair_dense_curly", "curly")]:
        paths.append(out / f"{name}.usda")
        _write_dense(out / "hair_small.usda", paths[-1], style)
    p = out / "hair_furnace.usda"
    write_hair_usd(str(p), hair_on_sphere(1000, seed=3, points=8), hair_inputs={"sigma_a": 0.0}, dome_radiance=1.0)
    _whiten_head(p)
    return paths + [p]


if __name__ == "__main__":
    for p in write_all(Path(sys.argv[1]) if len(sys.argv) > 1 else DATA):
        print(f"wrote {p} ({p.stat().st_size / 1e6:.2f} MB)")
