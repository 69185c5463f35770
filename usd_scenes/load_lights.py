"""UsdLux lights -> Light, with UsdLux radiance semantics and world-unit sizes.

Scale. The prim's world scale is factored out of Light.xform (which is rigid) into the sizes:
RectLight width x sx, height x sy; DiskLight radius x sqrt(sx sy); SphereLight radius x
(sx sy sz)^(1/3); CylinderLight length x sx, radius x sqrt(sy sz). Non-uniform scale of a
disk/sphere/cylinder cross-section, or a shear, cannot be represented: the loader warns and
uses those area-preserving means. A mirroring transform flips local X (all shapes are
symmetric in X) so the emitting side is kept.

Dome. Light.xform is the dome prim's world rotation. In the dome's local frame the lat-long
texture follows the OpenEXR convention that UsdLux adopts: +Y is the top pole; a direction
d has latitude asin(d.y) and longitude atan2(d.x, d.z); texel column u = (pi - lon) / (2 pi)
(times W), row v = (pi/2 - lat) / pi (times H), row 0 = top (+Y); see latlong_uv. So +Z
is the image centre and +X is a quarter of the way across. DomeLight_1 with poleAxis "Z" (or
"scene" on a Z-up stage) is pre-rotated so its pole is +Z. Light.texture holds the raw texels;
the emitted radiance is texel x Light.radiance (color x intensity x 2^exposure x colour
temperature). normalize has no effect on a dome.

Mesh lights (MeshLightAPI) have their normalize area computed from the mesh's world area.
"""

from __future__ import annotations

import math
import os

import numpy as np
from pxr import Usd, UsdLux

from .load_util import Ctx, split_rigid, warn, world_matrix
from .scene import Light, LightKind

KINDS = {"RectLight": LightKind.RECT, "DiskLight": LightKind.DISK,
         "SphereLight": LightKind.SPHERE, "CylinderLight": LightKind.CYLINDER,
         "DomeLight": LightKind.DOME, "DomeLight_1": LightKind.DOME}


def _finite(ctx: Ctx, prim: Usd.Prim, name: str, value, nonneg: bool = False) -> np.ndarray:
    v = np.asarray(value, dtype=np.float64)
    if not np.all(np.isfinite(v)):
        raise ctx.error(prim, name, f"must be finite, got {value}")
    if nonneg and np.any(v < 0):
        raise ctx.error(prim, name, f"must be >= 0, got {value}")
    return v


def _input(ctx: Ctx, prim: Usd.Prim, name: str, fallback):
    # UsdLux's own fallbacks apply when the prim is typed; the explicit one covers API-only use.
    return ctx.get(prim.GetAttribute(name), fallback)


def scale_factor(ctx: Ctx, prim: Usd.Prim) -> np.ndarray:
    """Emission multiplier: color x intensity x 2^exposure (x blackbody colour)."""
    color = _finite(ctx, prim, "inputs:color", _input(ctx, prim, "inputs:color", (1, 1, 1)), True)
    intensity = float(_finite(ctx, prim, "inputs:intensity",
                              _input(ctx, prim, "inputs:intensity", 1.0), True))
    exposure = float(_finite(ctx, prim, "inputs:exposure",
                             _input(ctx, prim, "inputs:exposure", 0.0)))
    out = color * intensity * 2.0 ** exposure
    if _input(ctx, prim, "inputs:enableColorTemperature", False):
        kelvin = float(_finite(ctx, prim, "inputs:colorTemperature",
                               _input(ctx, prim, "inputs:colorTemperature", 6500.0), True))
        out = out * np.asarray(UsdLux.BlackbodyTemperatureAsRgb(kelvin), dtype=np.float64)
    return out


def normalize(ctx: Ctx, prim: Usd.Prim) -> bool:
    return bool(_input(ctx, prim, "inputs:normalize", False))


def _size(ctx: Ctx, prim: Usd.Prim, name: str, fallback: float) -> float:
    return float(_finite(ctx, prim, name, _input(ctx, prim, name, fallback), nonneg=True))


def _shape(ctx: Ctx, prim: Usd.Prim, kind: LightKind, s: np.ndarray, light: Light) -> float:
    """Fill world-unit sizes; return the world-space emitting area."""
    path = prim.GetPath()
    if kind == LightKind.RECT:
        light.width = float(_size(ctx, prim, "inputs:width", 1.0) * s[0])
        light.height = float(_size(ctx, prim, "inputs:height", 1.0) * s[1])
        return light.width * light.height
    if kind == LightKind.DISK:
        if abs(s[0] - s[1]) > 1e-4 * max(s[0], s[1]):
            warn(f"{ctx.file}: {path}: non-uniform scale of a DiskLight; using sqrt(sx*sy)")
        light.radius = _size(ctx, prim, "inputs:radius", 0.5) * math.sqrt(float(s[0] * s[1]))
        return math.pi * light.radius ** 2
    if kind == LightKind.SPHERE:
        if np.ptp(s) > 1e-4 * s.max():
            warn(f"{ctx.file}: {path}: non-uniform scale of a SphereLight; using the cube root")
        light.radius = _size(ctx, prim, "inputs:radius", 0.5) * float(np.prod(s)) ** (1 / 3)
        return 4.0 * math.pi * light.radius ** 2
    if kind == LightKind.CYLINDER:
        if abs(s[1] - s[2]) > 1e-4 * max(s[1], s[2]):
            warn(f"{ctx.file}: {path}: non-uniform cross-section scale of a CylinderLight")
        light.length = float(_size(ctx, prim, "inputs:length", 1.0) * s[0])
        light.radius = _size(ctx, prim, "inputs:radius", 0.5) * math.sqrt(float(s[1] * s[2]))
        return 2.0 * math.pi * light.radius * light.length  # UsdLux: the caps do not emit
    return 0.0


def _read_exr(ctx: Ctx, prim: Usd.Prim, path: str) -> np.ndarray:
    import OpenEXR

    attr = "inputs:texture:file"
    if not os.path.isfile(path):
        raise ctx.error(prim, attr, f"texture file {path!r} not found")
    try:
        # Copy the pixels out while the file is open: leaving the context frees them.
        with OpenEXR.File(path) as f:
            ch = {name: np.array(c.pixels) for name, c in f.channels().items()}
    except Exception as e:  # OpenEXR raises plain exceptions for unreadable files
        raise ctx.error(prim, attr, f"cannot read EXR {path!r}: {e}") from e
    if "RGB" in ch or "RGBA" in ch:
        img = ch.get("RGB", ch.get("RGBA"))[..., :3]
    elif all(c in ch for c in "RGB"):
        img = np.stack([ch[c] for c in "RGB"], axis=-1)
    elif "Y" in ch:
        img = np.repeat(ch["Y"][..., None], 3, axis=-1)
    else:
        raise ctx.error(prim, attr, f"EXR {path!r} has no R, G, B (or Y) channels: {sorted(ch)}")
    img = img.astype(np.float32)
    if not np.all(np.isfinite(img)) or np.any(img < 0):
        raise ctx.error(prim, attr, f"EXR {path!r} has negative or non-finite texels")
    return img


def _texture_path(ctx: Ctx, prim: Usd.Prim) -> str | None:
    attr = prim.GetAttribute("inputs:texture:file")
    asset = ctx.get(attr)
    if not asset or not asset.path:
        return None
    if asset.resolvedPath:
        return asset.resolvedPath
    # Unresolved (missing file): report it relative to the layer that authored it.
    for spec in attr.GetPropertyStack(Usd.TimeCode.Default()):
        return spec.layer.ComputeAbsolutePath(asset.path)
    return asset.path


def _dome(ctx: Ctx, prim: Usd.Prim, light: Light, up_axis: str) -> None:
    fmt = _input(ctx, prim, "inputs:texture:format", "automatic")
    pole = _input(ctx, prim, "poleAxis", "Y") if prim.GetTypeName() == "DomeLight_1" else "Y"
    if pole == "Z" or (pole == "scene" and up_axis == "Z"):
        to_z = np.array([[1, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]], np.float32)
        light.xform = light.xform @ to_z  # local +Y (the texture's pole) onto +Z
    path = _texture_path(ctx, prim)
    if path is None:
        return
    if fmt not in ("automatic", "latlong"):
        raise ctx.error(prim, "inputs:texture:format", f"unsupported format {fmt!r} (latlong only)")
    img = _read_exr(ctx, prim, path)
    light.texture = img  # raw texels: emitted radiance = texel x light.radiance


def latlong_uv(d: np.ndarray) -> np.ndarray:
    """Reference (u, v) in [0, 1]^2 of unit directions (..., 3) in the dome's local frame."""
    lat = np.arcsin(np.clip(d[..., 1], -1.0, 1.0))
    lon = np.arctan2(d[..., 0], d[..., 2])
    return np.stack([(np.pi - lon) / (2 * np.pi), (np.pi / 2 - lat) / np.pi], axis=-1)


def load_light(ctx: Ctx, prim: Usd.Prim, up_axis: str) -> Light:
    kind = KINDS[prim.GetTypeName()]
    m = world_matrix(ctx, prim)
    try:
        rigid = split_rigid(m)
    except ValueError as e:
        raise ctx.error(prim, "xformOpOrder", str(e)) from e
    if rigid.sheared and kind != LightKind.DOME:
        warn(f"{ctx.file}: {prim.GetPath()}: sheared light transform; using its closest rigid frame")
    light = Light(path=str(prim.GetPath()), kind=kind, radiance=(0.0, 0.0, 0.0), xform=rigid.xform)
    area = _shape(ctx, prim, kind, rigid.scale, light)
    radiance = scale_factor(ctx, prim)
    if normalize(ctx, prim) and kind != LightKind.DOME:
        if area <= 0:
            raise ctx.error(prim, "inputs:normalize", "normalize needs a light of non-zero area")
        radiance = radiance / area
    light.radiance = tuple(float(c) for c in radiance)
    if kind == LightKind.DOME:
        _dome(ctx, prim, light, up_axis)
    return light
