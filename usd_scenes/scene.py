"""Host-side scene model: what a USD stage becomes before it is uploaded to a device.

Everything is in world space, in scene units, float32 numpy arrays. Radiance values already
include UsdLux's intensity, exposure, colour, colour temperature and normalisation.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np


class LightKind(enum.IntEnum):
    RECT = 0
    DISK = 1
    SPHERE = 2
    CYLINDER = 3
    DOME = 4
    MESH = 5


class MaterialKind(enum.IntEnum):
    PREVIEW = 0  # UsdPreviewSurface: Lambert diffuse + GGX specular
    HAIR = 1  # warp:hair (Chiang et al. 2016)


@dataclass
class Material:
    path: str
    kind: MaterialKind = MaterialKind.PREVIEW
    diffuse: tuple = (0.18, 0.18, 0.18)
    # Specular reflectance at normal incidence, with metallic already applied.
    f0: tuple = (0.04, 0.04, 0.04)
    metallic: float = 0.0
    roughness: float = 0.5
    alpha_x: float = 0.25
    alpha_y: float = 0.25
    emission: tuple = (0.0, 0.0, 0.0)
    # warp:hair inputs (pbrt-v4 defaults); sigma_a None means "from the melanin concentrations".
    hair: dict = field(default_factory=dict)

    @property
    def anisotropic(self) -> bool:
        return abs(self.alpha_x - self.alpha_y) > 1e-6 * max(self.alpha_x, self.alpha_y)


@dataclass
class Mesh:
    path: str
    points: np.ndarray  # (V, 3) world space
    triangles: np.ndarray  # (T, 3) int32 into points
    material: int = -1  # index into Scene.materials, -1 for the default material
    normals: np.ndarray | None = None  # (T, 3, 3) per triangle corner, world space
    tangents: np.ndarray | None = None  # (T, 3, 3) per triangle corner, world space
    uvs: np.ndarray | None = None  # (T, 3, 2) per triangle corner
    light: int = -1  # index into Scene.lights when this mesh emits


@dataclass
class Light:
    path: str
    kind: LightKind
    radiance: tuple  # emitted radiance (RGB), UsdLux semantics applied
    # (4, 4) rigid local-to-world (rotation + translation, column vectors: p_w = M @ p_l).
    # The loader factors any scale of the prim's transform into the sizes below, which are
    # therefore in world units.
    xform: np.ndarray
    width: float = 0.0  # RectLight, along local X
    height: float = 0.0  # RectLight, along local Y
    radius: float = 0.0  # Disk, Sphere, Cylinder
    length: float = 0.0  # Cylinder, along local X
    two_sided: bool = False  # Rect/Disk emit towards local -Z only unless this is set
    mesh: int = -1  # MESH: index into Scene.meshes
    # DOME: (H, W, 3) lat-long texels, or None for constant; emitted = texel x radiance.
    # Orientation: usd_scenes/load_lights.py (OpenEXR lat-long in the dome's local frame:
    # +Y pole at row 0, +Z at the image centre, +X a quarter across).
    texture: np.ndarray | None = None


@dataclass
class Curves:
    path: str
    points: np.ndarray  # (V, 3) world space control points
    vertex_counts: np.ndarray  # (C,) control points per curve
    widths: np.ndarray  # (V,) per vertex, or (1,) constant
    curve_type: str = "linear"  # "linear" | "cubic"
    basis: str = "bezier"  # "bezier" | "bspline" | "catmullRom" (cubic only)
    wrap: str = "nonperiodic"  # "nonperiodic" | "pinned"
    material: int = -1


@dataclass
class Camera:
    path: str = "<default>"
    xform: np.ndarray = field(default_factory=lambda: np.eye(4, dtype=np.float32))  # camera to world
    focal_length: float = 50.0  # UsdGeomCamera units (tenths of a scene unit)
    horizontal_aperture: float = 20.955
    vertical_aperture: float = 15.2908
    clipping_range: tuple = (0.01, 1.0e6)
    projection: str = "perspective"  # UsdGeomCamera projection: "perspective" | "orthographic"


@dataclass
class Scene:
    source: str
    meshes: list[Mesh] = field(default_factory=list)
    lights: list[Light] = field(default_factory=list)
    materials: list[Material] = field(default_factory=list)
    curves: list[Curves] = field(default_factory=list)
    camera: Camera = field(default_factory=Camera)
    resolution: tuple | None = None  # (W, H) from UsdRender.Settings, when authored
    meters_per_unit: float = 1.0
    up_axis: str = "Y"
    skipped: list[str] = field(default_factory=list)  # prims not supported, with reasons

    @property
    def triangle_count(self) -> int:
        return int(sum(len(m.triangles) for m in self.meshes))

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        pts = [m.points for m in self.meshes] + [c.points for c in self.curves]
        if not pts:
            return np.zeros(3, np.float32), np.zeros(3, np.float32)
        allp = np.concatenate(pts)
        return allp.min(0), allp.max(0)


def transformed(scene: Scene, scale: float = 1.0, offset=(0.0, 0.0, 0.0)) -> Scene:
    """A copy of `scene` scaled about the origin and then translated: p -> scale * p + offset.
    Radiance is unchanged, so a renderer should produce the same image (stress tests)."""
    import copy

    off = np.asarray(offset, np.float64)
    s = copy.deepcopy(scene)

    def pts(p):
        return (np.asarray(p, np.float64) * scale + off).astype(np.float32)

    def rigid(m):
        m = np.array(m, np.float64)
        m[:3, 3] = m[:3, 3] * scale + off
        return m.astype(np.float32)

    for m in s.meshes:
        m.points = pts(m.points)
    for c in s.curves:
        c.points = pts(c.points)
        c.widths = (np.asarray(c.widths, np.float64) * scale).astype(np.float32)
    for light in s.lights:
        light.xform = rigid(light.xform)
        light.width, light.height = light.width * scale, light.height * scale
        light.radius, light.length = light.radius * scale, light.length * scale
    s.camera.xform = rigid(s.camera.xform)
    s.camera.clipping_range = tuple(c * scale for c in s.camera.clipping_range)
    return s
