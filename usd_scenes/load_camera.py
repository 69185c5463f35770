"""Camera and resolution: UsdGeom.Camera, UsdRender.Settings, and a default framing.

Choice. The camera named by the UsdRender.Settings prim (the stage's renderSettingsPrimPath
if authored, else the first Settings prim; its own camera relationship, else its first
product's) wins; else the first UsdGeom.Camera in traversal order; else a default camera.

Default camera. It keeps Camera's default lens (50 / 20.955 x 15.2908) and looks at the centre
of the scene bounds from the front and slightly above: from direction (0, 0.35, 1) in a Y-up
stage, (0, -1, 0.35) in a Z-up stage, far enough that the bounding sphere fits the vertical
field of view. Camera.xform is made rigid (scale of the camera prim is dropped).
"""

from __future__ import annotations

import math

import numpy as np
from pxr import Usd, UsdGeom, UsdRender

from .load_util import Ctx, split_rigid, world_matrix
from .scene import Camera


def read_camera(ctx: Ctx, prim: Usd.Prim) -> Camera:
    cam = UsdGeom.Camera(prim)

    def pos(attr, name: str) -> float:
        v = float(ctx.get(attr))
        if not math.isfinite(v) or v <= 0:
            raise ctx.error(prim, name, f"must be finite and > 0, got {v}")
        return v

    near, far = ctx.get(cam.GetClippingRangeAttr())
    if not (0 <= near < far) or not math.isfinite(near):
        raise ctx.error(prim, "clippingRange", f"needs 0 <= near < far, got ({near}, {far})")
    try:
        xform = split_rigid(world_matrix(ctx, prim)).xform
    except ValueError as e:
        raise ctx.error(prim, "xformOpOrder", str(e)) from e
    return Camera(
        path=str(prim.GetPath()), xform=xform,
        focal_length=pos(cam.GetFocalLengthAttr(), "focalLength"),
        horizontal_aperture=pos(cam.GetHorizontalApertureAttr(), "horizontalAperture"),
        vertical_aperture=pos(cam.GetVerticalApertureAttr(), "verticalAperture"),
        clipping_range=(float(near), float(far)),
        projection=str(ctx.get(cam.GetProjectionAttr(), "perspective")))


def default_camera(lo: np.ndarray, hi: np.ndarray, up_axis: str) -> Camera:
    cam = Camera()
    centre = 0.5 * (lo.astype(np.float64) + hi)
    radius = max(0.5 * float(np.linalg.norm(hi.astype(np.float64) - lo)), 1e-3)
    up = np.array([0.0, 0.0, 1.0]) if up_axis == "Z" else np.array([0.0, 1.0, 0.0])
    back = np.array([0.0, -1.0, 0.35]) if up_axis == "Z" else np.array([0.0, 0.35, 1.0])
    back /= np.linalg.norm(back)
    half_fov = math.atan(0.5 * min(cam.horizontal_aperture, cam.vertical_aperture)
                         / cam.focal_length)
    dist = radius / math.sin(half_fov)
    z = back  # the camera looks along its -Z
    x = np.cross(up, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = x, y, z, centre + dist * back
    cam.xform = m.astype(np.float32)
    cam.clipping_range = (max(1e-3, 0.01 * dist), dist + 4.0 * radius)
    return cam


def render_settings(ctx: Ctx) -> UsdRender.Settings | None:
    stage = ctx.stage
    path = stage.GetMetadata("renderSettingsPrimPath") if stage.HasMetadata(
        "renderSettingsPrimPath") else ""
    if path:
        prim = stage.GetPrimAtPath(path)
        if not prim or not prim.IsA(UsdRender.Settings):
            raise ctx.error(str(path), "renderSettingsPrimPath",
                            "stage metadata names a prim that is not a RenderSettings")
        return UsdRender.Settings(prim)
    for prim in stage.Traverse():
        if prim.IsA(UsdRender.Settings):
            return UsdRender.Settings(prim)
    return None


def settings_camera_and_resolution(ctx: Ctx) -> tuple[str | None, tuple | None]:
    settings = render_settings(ctx)
    if settings is None:
        return None, None
    prim = settings.GetPrim()
    res = None
    attr = settings.GetResolutionAttr()
    if attr.HasAuthoredValue():
        w, h = ctx.get(attr)
        if w <= 0 or h <= 0:
            raise ctx.error(prim, "resolution", f"must be positive, got ({w}, {h})")
        res = (int(w), int(h))
    targets = settings.GetCameraRel().GetForwardedTargets()
    if not targets:
        for product in settings.GetProductsRel().GetForwardedTargets():
            p = UsdRender.Product(ctx.stage.GetPrimAtPath(product))
            if p:
                targets = p.GetCameraRel().GetForwardedTargets()
                if res is None and p.GetResolutionAttr().HasAuthoredValue():
                    res = tuple(int(v) for v in ctx.get(p.GetResolutionAttr()))
            if targets:
                break
    if not targets:
        return None, res
    cam = ctx.stage.GetPrimAtPath(targets[0])
    if not cam or not cam.IsA(UsdGeom.Camera):
        raise ctx.error(prim, "camera", f"target {targets[0]} is not a UsdGeom.Camera")
    return str(targets[0]), res
