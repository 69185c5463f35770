"""UsdShade materials -> Material (UsdPreviewSurface and warp:hair).

Inputs are read as authored values (or through connections to material interface inputs).
An input driven by a texture or other shader output is not evaluated: its UsdPreviewSurface
fallback is used and the material is listed in Scene.skipped. In the specular workflow
(useSpecularWorkflow = 1) UsdPreviewSurface ignores metallic, so f0 = specularColor and
metallic is stored as 0; in the metallic workflow f0 = lerp(((ior-1)/(ior+1))^2, diffuse,
metallic) and diffuse is scaled by (1 - metallic).
"""

from __future__ import annotations

import math

import numpy as np
from pxr import Usd, UsdShade

from .load_util import Ctx
from .scene import Material, MaterialKind

ALPHA_MIN, ALPHA_MAX = 1e-4, 1.0

# pbrt-v4 HairMaterial defaults (sigma_a None: derived from the melanin concentrations).
HAIR_DEFAULTS = {"eumelanin": 1.3, "pheomelanin": 0.0, "sigma_a": None, "beta_m": 0.3,
                 "beta_n": 0.3, "alpha": 2.0, "eta": 1.55}

PREVIEW_DEFAULTS = {"diffuseColor": (0.18, 0.18, 0.18), "emissiveColor": (0.0, 0.0, 0.0),
                    "useSpecularWorkflow": 0, "specularColor": (0.0, 0.0, 0.0),
                    "metallic": 0.0, "roughness": 0.5, "ior": 1.5}


class MaterialTable:
    """Converts each bound UsdShade.Material once; hands out indices into Scene.materials."""

    def __init__(self, ctx: Ctx) -> None:
        self.ctx = ctx
        self.materials: list[Material] = []
        self._index: dict[str, int] = {}

    def index_of(self, prim: Usd.Prim) -> int:
        bound, _ = UsdShade.MaterialBindingAPI(prim).ComputeBoundMaterial()
        if not bound:
            return -1
        key = str(bound.GetPath())
        if key not in self._index:
            mat = convert(self.ctx, bound)
            self._index[key] = -1 if mat is None else len(self.materials)
            if mat is not None:
                self.materials.append(mat)
        return self._index[key]


def _input(ctx: Ctx, shader: UsdShade.Shader, name: str, fallback, note: list):
    inp = shader.GetInput(name)
    if not inp:
        return fallback
    for attr in inp.GetValueProducingAttributes():
        if UsdShade.Input.IsInput(attr):
            value = ctx.get(attr)
            return fallback if value is None else value
        note.append(name)  # driven by a shader output (texture, ...): not evaluated
        return fallback
    return fallback


def _alpha(ctx: Ctx, shader: UsdShade.Shader, name: str, value: float) -> float:
    if not math.isfinite(value) or value < 0:
        raise ctx.error(shader.GetPrim(), f"inputs:{name}", f"must be finite and >= 0, got {value}")
    return float(min(max(value, ALPHA_MIN), ALPHA_MAX))


def _check_range(ctx: Ctx, shader, name: str, value, lo: float, hi: float) -> None:
    v = np.asarray(value, dtype=np.float64)
    if not np.all(np.isfinite(v)) or np.any(v < lo) or np.any(v > hi):
        raise ctx.error(shader.GetPrim(), f"inputs:{name}", f"must lie in [{lo}, {hi}], got {value}")


def preview(ctx: Ctx, path: str, shader: UsdShade.Shader) -> Material:
    note: list[str] = []
    get = {k: _input(ctx, shader, k, v, note) for k, v in PREVIEW_DEFAULTS.items()}
    diffuse = np.asarray(get["diffuseColor"], dtype=np.float64)
    for name, lo, hi in [("diffuseColor", 0, 1), ("metallic", 0, 1), ("roughness", 0, 1),
                         ("ior", 1e-3, 1e3), ("specularColor", 0, 1)]:
        _check_range(ctx, shader, name, get[name], lo, hi)
    emission = np.asarray(get["emissiveColor"], dtype=np.float64)
    _check_range(ctx, shader, "emissiveColor", emission, 0.0, math.inf)
    roughness = float(get["roughness"])
    if int(get["useSpecularWorkflow"]):
        metallic, f0 = 0.0, np.asarray(get["specularColor"], dtype=np.float64)
    else:
        metallic = float(get["metallic"])
        ior = float(get["ior"])
        f0_d = ((ior - 1.0) / (ior + 1.0)) ** 2
        f0 = f0_d * (1.0 - metallic) + diffuse * metallic
        diffuse = diffuse * (1.0 - metallic)

    alpha = roughness * roughness
    aniso = float(_input(ctx, shader, "anisotropy", 0.0, note))
    _check_range(ctx, shader, "anisotropy", aniso, 0.0, 1.0)
    aspect = math.sqrt(1.0 - 0.9 * aniso)  # Burley 2012
    ax, ay = alpha / aspect, alpha * aspect
    ax = _input(ctx, shader, "alphaX", ax, note)  # explicit alphas override the mapping
    ay = _input(ctx, shader, "alphaY", ay, note)
    if note:
        ctx.skipped.append(f"{path}: inputs {', '.join(sorted(set(note)))} are driven by "
                           "shader outputs (textures are not supported); fallbacks used")
    return Material(
        path=path, kind=MaterialKind.PREVIEW, diffuse=tuple(map(float, diffuse)),
        f0=tuple(map(float, f0)), metallic=metallic, roughness=roughness,
        alpha_x=_alpha(ctx, shader, "alphaX", float(ax)),
        alpha_y=_alpha(ctx, shader, "alphaY", float(ay)),
        emission=tuple(map(float, emission)))


def hair(ctx: Ctx, path: str, shader: UsdShade.Shader) -> Material:
    note: list[str] = []
    params = {}
    for name, default in HAIR_DEFAULTS.items():
        value = _input(ctx, shader, name, default, note)
        if value is not None:
            value = tuple(map(float, value)) if name == "sigma_a" else float(value)
            if not np.all(np.isfinite(value)) or np.any(np.asarray(value) < 0):
                raise ctx.error(shader.GetPrim(), f"inputs:{name}", f"must be finite and >= 0, got {value!r}")
        params[name] = value
    for name in ("beta_m", "beta_n"):
        _check_range(ctx, shader, name, params[name], 0.0, 1.0)
    return Material(path=path, kind=MaterialKind.HAIR, hair=params)


def convert(ctx: Ctx, material: UsdShade.Material) -> Material | None:
    path = str(material.GetPath())
    shader = material.ComputeSurfaceSource()[0]
    if not shader:
        ctx.skipped.append(f"{path}: material has no surface shader; default material used")
        return None
    shader_id = shader.GetShaderId() or ""
    if shader_id == "UsdPreviewSurface":
        return preview(ctx, path, shader)
    if shader_id == "warp:hair":
        return hair(ctx, path, shader)
    raise ctx.error(shader.GetPrim(), "info:id",
                    f"unknown shader id {shader_id!r} (supported: UsdPreviewSurface, warp:hair)")
