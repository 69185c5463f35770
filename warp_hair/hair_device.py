"""Scene.curves -> the device data the hair path tracer takes: a CurveBVH plus one
HairMaterial per Curves prim (indexed by CurveHit.prim).

Kept apart from usd_scenes.device so that scenes without curves never build any of it.
A scene without curves still gets a valid `HairData` (one zero-width segment far away and
`enabled = 0`), so that one compiled kernel serves both cases.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import warp as wp

from usd_scenes.scene import MaterialKind, Scene
from .bsdf import HairMaterial, hair_material
from .curves import CurveBVH, CurveGeometry, Segments, curves_to_segments

DEFAULT_SPLIT_ASPECT = 8.0  # curves.split_long_segments; 8 beat none, 4 and 2 in rays/s (CPU, 10k strands)


@wp.struct
class HairData:
    curves: CurveGeometry
    materials: wp.array[HairMaterial]  # per Curves prim
    enabled: int  # 0: the scene has no curves, skip every curve query


@dataclass
class DeviceHair:
    """Owns the device arrays behind `data` (keep it alive while kernels use `data`)."""
    data: HairData
    bvh: CurveBVH
    materials: wp.array
    segments: int
    strands: int


def _empty_segments() -> Segments:
    z3 = np.full((1, 3), 1.0e20, np.float32)
    z = np.zeros(1, np.float32)
    i = np.zeros(1, np.int32)
    return Segments(z3, z3.copy(), z, z, i, i, z)


def hair_materials(scene: Scene) -> list[HairMaterial]:
    """One HairMaterial per Curves prim; a prim without a warp:hair material gets pbrt's defaults."""
    out = []
    for c in scene.curves:
        m = scene.materials[c.material] if 0 <= c.material < len(scene.materials) else None
        out.append(hair_material(m.hair if m is not None and m.kind == MaterialKind.HAIR else None))
    return out or [hair_material(None)]


def upload_hair(scene: Scene, device: str | None = None, split_aspect: float | None = DEFAULT_SPLIT_ASPECT,
                max_error: float | None = None, builder: str = "ploc") -> DeviceHair:
    """Tessellate, split and build the BVH of the scene's curves on `device`."""
    seg = curves_to_segments(scene.curves, max_error) if scene.curves else _empty_segments()
    bvh = CurveBVH(seg, device, split_aspect if scene.curves else None, builder)
    mats = wp.array(hair_materials(scene), dtype=HairMaterial, device=bvh.device)
    d = HairData()
    d.curves = bvh.geometry
    d.materials = mats
    d.enabled = 1 if scene.curves else 0
    strands = int(sum(len(c.vertex_counts) for c in scene.curves))
    return DeviceHair(d, bvh, mats, len(bvh.segments.p0) if scene.curves else 0, strands)
