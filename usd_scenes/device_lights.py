"""Lights for device upload: one LightData record per UsdLux light, its power for light
selection, and the dome texture's sampling distribution."""

from __future__ import annotations

import numpy as np
import warp as wp

from .device_types import LightData
from .scene import LightKind, Scene


def luminance(c) -> float:
    return 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]


def light_record(light, scene: Scene, tri_offsets, points, tris, emit_tris, emit_cdf):
    """One LightData plus its power, used to pick lights in proportion to what they emit."""
    r = LightData()
    m = np.asarray(light.xform, np.float64)
    rot, c = m[:3, :3], m[:3, 3]
    x, y, z = rot[:, 0], rot[:, 1], rot[:, 2]
    r.kind = int(light.kind)
    r.radiance = wp.vec3(*light.radiance)
    r.center = wp.vec3(*c)
    r.ax, r.ay, r.n = wp.vec3(*x), wp.vec3(*y), wp.vec3(*z)
    r.radius = float(light.radius)
    r.half_length = 0.5 * float(light.length)
    r.two_sided = int(light.two_sided)
    r.tri_start = r.tri_count = 0
    k = light.kind
    if k == LightKind.RECT:
        r.ax, r.ay = wp.vec3(*(x * 0.5 * light.width)), wp.vec3(*(y * 0.5 * light.height))
        r.n = wp.vec3(*(-z))
        area = light.width * light.height
    elif k == LightKind.DISK:
        r.n = wp.vec3(*(-z))
        area = np.pi * light.radius**2
    elif k == LightKind.SPHERE:
        area = 4.0 * np.pi * light.radius**2
    elif k == LightKind.CYLINDER:
        area = 2.0 * np.pi * light.radius * light.length
    elif k == LightKind.MESH:
        first = tri_offsets[light.mesh]
        ids = first + np.arange(len(scene.meshes[light.mesh].triangles))
        p = points[tris[ids]]
        a = 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)
        area = float(a.sum())
        r.tri_start, r.tri_count = len(emit_tris), len(ids)
        emit_tris.extend(ids.tolist())
        emit_cdf.extend((np.cumsum(a) / max(area, 1e-30)).tolist())
    else:  # DOME: power over the scene's bounding disc, to weigh it against area lights
        area = np.pi * scene_radius(scene) ** 2
        if light.texture is not None:
            r.radiance = wp.vec3(1.0, 1.0, 1.0)  # the texture carries the radiance
    r.area = float(area)
    lum = luminance(light.radiance) if light.texture is None else float(np.mean(light.texture @ [0.2126, 0.7152, 0.0722]))
    sides = 2.0 if (light.two_sided or k in (LightKind.SPHERE, LightKind.CYLINDER)) else 1.0
    return r, max(lum, 0.0) * area * (4.0 if k == LightKind.DOME else sides)


def scene_radius(scene: Scene) -> float:
    lo, hi = scene.bounds()
    return max(0.5 * float(np.linalg.norm(np.asarray(hi, np.float64) - lo)), 1e-6)


def dome_arrays(light):
    """Texels and the piecewise-constant 2D distribution (rows weighted by sin(theta))."""
    tex = np.asarray(light.texture, np.float64) * np.asarray(light.radiance, np.float64)
    h, w, _ = tex.shape
    theta = (np.arange(h) + 0.5) / h * np.pi
    weight = (tex @ [0.2126, 0.7152, 0.0722]) * np.sin(theta)[:, None] + 1e-12
    row_sum = weight.sum(1)
    cond = np.concatenate([np.zeros((h, 1)), np.cumsum(weight, 1) / row_sum[:, None]], 1)
    marg = np.concatenate([[0.0], np.cumsum(row_sum) / row_sum.sum()])
    cond[:, -1], marg[-1] = 1.0, 1.0
    return tex.reshape(-1, 3), marg, cond.reshape(-1), w, h
