"""Scene -> DeviceScene: one wp.Mesh BVH over all triangles plus flat light/material arrays.

Kernels receive a single `SceneData` struct, so every integrator sees the same layout.
Tangents come from `primvars:tangents` when authored, else from the first UV direction
(dP/du), else from the fixed rule in `fallback_tangent`: world +X projected onto the tangent
plane, or world +Z where the normal is within ~2.6 degrees of X.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import warp as wp

from .device_lights import dome_arrays, light_record, scene_radius
from .device_types import LightData, MaterialData, SceneData  # noqa: F401  (kernels import them from here)
from .scene import LightKind, MaterialKind, Scene


@dataclass
class DeviceScene:
    """Device arrays for one Scene; keeps the wp.Mesh alive for as long as `data` is used."""

    data: SceneData
    mesh: wp.Mesh
    device: str
    has_aniso: bool
    has_curves: bool
    stats: dict = field(default_factory=dict)
    derived: dict = field(default_factory=dict, repr=False)  # see cached()

    def cached(self, key: tuple, build):
        """What a method derives from the scene alone (LTC light data, occluders), built on the
        first call and reused, as the BVH is: later frames of the same upload pay only shading.
        `key` names the data and every setting it depends on."""
        if key not in self.derived:
            self.derived[key] = build()
        return self.derived[key]


def fallback_tangent(n: np.ndarray) -> np.ndarray:
    ref = np.where(np.abs(n[..., :1]) < 0.999, [[1.0, 0.0, 0.0]], [[0.0, 0.0, 1.0]])
    t = ref - np.sum(ref * n, -1, keepdims=True) * n
    return t / np.maximum(np.linalg.norm(t, axis=-1, keepdims=True), 1e-30)


def _uv_tangents(p: np.ndarray, uv: np.ndarray) -> np.ndarray | None:
    """Per-triangle dP/du from corner positions (T,3,3) and uvs (T,3,2); None where degenerate."""
    e1, e2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    d1, d2 = uv[:, 1] - uv[:, 0], uv[:, 2] - uv[:, 0]
    det = d1[:, 0] * d2[:, 1] - d2[:, 0] * d1[:, 1]
    t = (e1 * d2[:, 1:2] - e2 * d1[:, 1:2]) / np.where(np.abs(det) > 1e-20, det, 1.0)[:, None]
    ok = (np.abs(det) > 1e-20) & (np.linalg.norm(t, axis=1) > 0)
    return np.where(ok[:, None], t, np.nan)


def _mesh_arrays(scene: Scene):
    pts, tris, mats, lights, normals, tangents, offsets = [], [], [], [], [], [], []
    base = 0
    for m in scene.meshes:
        offsets.append(sum(len(x) for x in tris))
        p = np.asarray(m.points, np.float64)
        t = np.asarray(m.triangles, np.int64)
        corners = p[t]  # (T, 3, 3)
        ng = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
        ng /= np.maximum(np.linalg.norm(ng, axis=1, keepdims=True), 1e-30)
        n = np.asarray(m.normals, np.float64) if m.normals is not None else np.repeat(ng[:, None], 3, 1)
        if m.tangents is not None:
            tg = np.asarray(m.tangents, np.float64)
        else:
            tg = np.repeat(fallback_tangent(ng)[:, None], 3, 1)
            if m.uvs is not None:
                tu = _uv_tangents(corners, np.asarray(m.uvs, np.float64))
                good = ~np.isnan(tu[:, 0])
                tg[good] = np.repeat(tu[good][:, None], 3, 1)
        pts.append(p)
        tris.append(t + base)
        base += len(p)
        mats.append(np.full(len(t), m.material + 1, np.int32))  # slot 0 is the default material
        lights.append(np.full(len(t), m.light, np.int32))
        normals.append(n.reshape(-1, 3))
        tangents.append(tg.reshape(-1, 3))
    if not pts:
        raise ValueError(f"{scene.source}: the scene has no meshes to render")
    cat = np.concatenate
    return cat(pts), cat(tris), cat(mats), cat(lights), cat(normals), cat(tangents), offsets


def _material_records(scene: Scene) -> list:
    out = []
    default = MaterialData()
    default.kind, default.diffuse, default.f0 = 0, wp.vec3(0.18, 0.18, 0.18), wp.vec3(0.04, 0.04, 0.04)
    default.alpha_x = default.alpha_y = 0.25
    out.append(default)
    for m in scene.materials:
        r = MaterialData()
        r.kind = int(m.kind)
        r.diffuse = wp.vec3(*m.diffuse)
        r.f0 = wp.vec3(*m.f0)
        r.alpha_x, r.alpha_y = float(m.alpha_x), float(m.alpha_y)
        out.append(r)
    return out


# SAH trees trace faster than Warp's GPU default (LBVH) and take longer to build, which a
# renderer does once per scene; benchmarks.pt_throughput --bvh compares them.
BVH_CONSTRUCTOR = "sah"
BVH_LEAF_SIZE = 4


def upload(scene: Scene, device: str | None = None, bvh: str | None = None, leaf_size: int | None = None) -> DeviceScene:
    """Build the BVH and flat arrays for `scene` on `device` ("cpu", "cuda:0", ...)."""
    device = str(wp.get_device(device))
    pts, tris, mats, tri_light, normals, tangents, offsets = _mesh_arrays(scene)
    emit_tris, emit_cdf, records, power = [], [], [], []
    dome = -1
    for i, light in enumerate(scene.lights):
        rec, pw = light_record(light, scene, offsets, pts, tris, emit_tris, emit_cdf)
        records.append(rec)
        power.append(pw)
        if light.kind == LightKind.DOME:
            dome = i
    d = SceneData()
    arr = lambda a, dt: wp.array(a, dtype=dt, device=device)  # noqa: E731
    mesh = wp.Mesh(points=arr(pts.astype(np.float32), wp.vec3), indices=arr(tris.reshape(-1).astype(np.int32), wp.int32),
                   bvh_constructor=bvh or BVH_CONSTRUCTOR, bvh_leaf_size=leaf_size or BVH_LEAF_SIZE)
    d.mesh, d.points, d.indices = mesh.id, mesh.points, mesh.indices
    d.tri_material, d.tri_light = arr(mats, wp.int32), arr(tri_light, wp.int32)
    d.corner_normals = arr(normals.astype(np.float32), wp.vec3)
    d.corner_tangents = arr(tangents.astype(np.float32), wp.vec3)
    d.materials = wp.array(_material_records(scene), dtype=MaterialData, device=device)
    d.num_lights = len(records)
    d.lights = wp.array(records or [LightData()], dtype=LightData, device=device)
    total = float(sum(power))
    cdf = np.concatenate([[0.0], np.cumsum(power) / total]) if total > 0 else np.linspace(0, 1, len(power) + 1)
    d.light_cdf = arr(cdf.astype(np.float32), float)
    d.emit_tris = arr(np.asarray(emit_tris or [0], np.int32), wp.int32)
    d.num_emit_tris = len(emit_tris)
    d.emit_cdf = arr(np.asarray(emit_cdf or [1.0], np.float32), float)
    d.dome = dome
    d.dome_to_local = wp.mat33(np.eye(3, dtype=np.float32))
    d.dome_w = d.dome_h = 0
    texels, marg, cond = [wp.vec3(0.0, 0.0, 0.0)], [0.0, 1.0], [0.0, 1.0]
    if dome >= 0:
        light = scene.lights[dome]
        d.dome_to_local = wp.mat33(np.asarray(light.xform, np.float32)[:3, :3].T)
        if light.texture is not None:
            texels, marg, cond, d.dome_w, d.dome_h = dome_arrays(light)
    d.dome_texels = arr(np.asarray(texels, np.float32).reshape(-1, 3), wp.vec3)
    d.dome_marginal = arr(np.asarray(marg, np.float32), float)
    d.dome_conditional = arr(np.asarray(cond, np.float32), float)
    radius = scene_radius(scene)
    d.scene_radius = radius
    d.ray_eps = 1.0e-6 * radius
    has_aniso = any(m.anisotropic for m in scene.materials if m.kind == MaterialKind.PREVIEW)
    stats = {"triangles": int(len(tris)), "lights": len(records), "emitting_triangles": len(emit_tris)}
    return DeviceScene(d, mesh, device, has_aniso, bool(scene.curves), stats)
