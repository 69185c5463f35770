"""USD stage -> host Scene, with validation and located errors.

`load_stage(path)` opens a stage (usda, usdc, usdz), walks it once (instance proxies
included, invisible subtrees excluded) and hands each prim to its reader:

- UsdGeom.Mesh -> load_mesh (triangulation, primvars), BasisCurves -> load_curves, hair
  GenerativeProcedurals (proceduralSystem "warpPbrHair") -> load_procedural;
- UsdLux Rect/Disk/Sphere/Cylinder/Dome lights -> load_lights; MeshLightAPI meshes and meshes
  with an emissive UsdPreviewSurface become LightKind.MESH lights;
- materials (load_materials) are converted once per bound UsdShade.Material;
- camera and resolution come from load_camera.

Bad input raises SceneError (usd_scenes.errors). Prims we cannot render are skipped, listed
in Scene.skipped and reported in ONE warning per load. The evaluation time rule is in
load_util.
"""

from __future__ import annotations

import os
import re

import numpy as np
from pxr import Sdf, Tf, Usd, UsdGeom, UsdLux

from .errors import SceneError
from .load_camera import default_camera, read_camera, settings_camera_and_resolution
from .load_curves import load_curves
from .load_lights import KINDS, load_light, normalize, scale_factor
from .load_materials import MaterialTable
from .load_mesh import load_mesh, mesh_area
from .load_procedural import is_hair_procedural, load_hair_procedural
from .load_util import Ctx, warn
from .scene import Light, LightKind, Scene

# Prims that carry no geometry of their own: walked through without comment.
_STRUCTURAL = {"", "Xform", "Scope", "Material", "Shader", "NodeGraph", "GeomSubset",
               "RenderSettings", "RenderProduct", "RenderVar", "RenderPass", "Camera"}


def open_stage(path: str) -> Usd.Stage:
    file = str(path)
    if not os.path.isfile(file):
        raise SceneError(file, "/", "-", "file not found")
    try:
        layer = Sdf.Layer.FindOrOpen(file)
    except Tf.ErrorException as e:
        raise SceneError(file, "/", "-", f"cannot parse layer: {_first_line(e)}") from e
    if layer is None:
        raise SceneError(file, "/", "-", "cannot open layer (unknown format or unreadable)")
    try:
        stage = Usd.Stage.Open(layer)
    except Tf.ErrorException as e:
        raise SceneError(file, "/", "-", f"cannot open stage: {_first_line(e)}") from e
    if stage is None:
        raise SceneError(file, "/", "-", "cannot open stage")
    # A reference or sublayer that cannot be opened is a broken scene, not a partial one.
    errors = stage.GetCompositionErrors() if hasattr(stage, "GetCompositionErrors") else []
    if errors:
        site = getattr(errors[0], "rootSite", None)
        prim = str(getattr(site, "path", "/") or "/")
        raise SceneError(file, prim, "references/sublayers", f"composition error: {errors[0]}")
    return stage


def _first_line(e: Exception) -> str:
    # Tf errors start with the C++ function and source location; keep the parser's message.
    text = " ".join(str(e).split())
    text = re.sub(r"Error in '.*?' at line \d+ in file \S+ : ", "", text)
    text = re.sub(r"pxrInternal_v\w+::", "", text).strip("' ")
    return text[:300]


def _mesh_light(ctx: Ctx, prim: Usd.Prim, mesh_index: int, area: float, emission) -> Light:
    if prim.HasAPI(UsdLux.MeshLightAPI):
        radiance = scale_factor(ctx, prim)
        if normalize(ctx, prim):
            if area <= 0:
                raise ctx.error(prim, "inputs:normalize", "normalize needs a mesh of non-zero area")
            radiance = radiance / area
    else:
        radiance = np.asarray(emission, dtype=np.float64)
    two_sided = bool(ctx.get(UsdGeom.Mesh(prim).GetDoubleSidedAttr(), False))
    return Light(path=str(prim.GetPath()), kind=LightKind.MESH,
                 radiance=tuple(float(c) for c in radiance), xform=np.eye(4, dtype=np.float32),
                 two_sided=two_sided, mesh=mesh_index)


def _add_mesh(ctx: Ctx, scene: Scene, prim: Usd.Prim, table: MaterialTable) -> None:
    parts = load_mesh(ctx, prim, table.index_of)
    is_api_light = prim.HasAPI(UsdLux.MeshLightAPI)
    # MeshLightAPI normalisation uses the whole mesh's area, not one GeomSubset part's.
    total_area = sum(mesh_area(m) for m in parts)
    for mesh in parts:
        emission = (table.materials[mesh.material].emission if mesh.material >= 0
                    else (0.0, 0.0, 0.0))
        scene.meshes.append(mesh)
        if is_api_light or any(c > 0 for c in emission):
            mesh.light = len(scene.lights)
            scene.lights.append(_mesh_light(ctx, prim, len(scene.meshes) - 1, total_area, emission))


def _walk(ctx: Ctx, scene: Scene, table: MaterialTable) -> list[Usd.Prim]:
    cameras = []
    up_axis = scene.up_axis
    it = iter(Usd.PrimRange(ctx.stage.GetPseudoRoot(),
                            Usd.TraverseInstanceProxies(Usd.PrimDefaultPredicate)))
    for prim in it:
        if prim.IsPseudoRoot():
            continue
        type_name = str(prim.GetTypeName())
        img = UsdGeom.Imageable(prim)
        if img and img.GetVisibilityAttr().Get() == UsdGeom.Tokens.invisible:
            it.PruneChildren()
            continue
        if img and img.GetPurposeAttr().Get() in (UsdGeom.Tokens.guide, UsdGeom.Tokens.proxy):
            it.PruneChildren()  # not rendered by a "render" purpose renderer
            continue
        if type_name == "Mesh":
            _add_mesh(ctx, scene, prim, table)
        elif type_name == "BasisCurves":
            scene.curves.append(load_curves(ctx, prim, table.index_of(prim)))
        elif type_name == "GenerativeProcedural" and is_hair_procedural(ctx, prim):
            scene.curves.append(load_hair_procedural(ctx, prim, table.index_of(prim)))
        elif type_name in KINDS:
            scene.lights.append(load_light(ctx, prim, up_axis))
        elif type_name == "Camera":
            cameras.append(prim)
        elif type_name not in _STRUCTURAL:
            kind = "light" if prim.HasAPI(UsdLux.LightAPI) else "prim"
            ctx.skipped.append(f"{prim.GetPath()} ({type_name or 'untyped'}): unsupported {kind}")
            if type_name == "PointInstancer" or prim.IsA(UsdGeom.Gprim):
                it.PruneChildren()
    return cameras


def load_stage(path: str) -> Scene:
    """Read a USD stage into a host-side Scene (see the module docstring)."""
    file = os.path.abspath(str(path))
    stage = open_stage(file)
    ctx = Ctx(file=file, stage=stage)
    up = UsdGeom.GetStageUpAxis(stage)
    scene = Scene(source=file, up_axis=str(up), meters_per_unit=float(
        UsdGeom.GetStageMetersPerUnit(stage)))
    table = MaterialTable(ctx)
    try:
        cameras = _walk(ctx, scene, table)
        cam_path, scene.resolution = settings_camera_and_resolution(ctx)
        if cam_path is not None:
            scene.camera = read_camera(ctx, stage.GetPrimAtPath(cam_path))
        elif cameras:
            scene.camera = read_camera(ctx, cameras[0])
        else:
            scene.camera = default_camera(*scene.bounds(), scene.up_axis)
    except Tf.ErrorException as e:  # a pxr error while reading values: still located
        raise SceneError(file, "/", "-", f"USD error: {_first_line(e)}") from e
    scene.materials = table.materials
    scene.skipped = ctx.skipped
    if scene.skipped:
        warn(f"{file}: skipped {len(scene.skipped)} unsupported item(s):\n  "
             + "\n  ".join(scene.skipped))
    return scene
