"""Pinhole camera rays for a UsdGeom.Camera: looks along local -Z with +Y up; apertures and
focal length share units, so only their ratio matters. The horizontal aperture is honoured
and the vertical extent follows the image's aspect ratio (a "horizontal fit")."""

import numpy as np
import warp as wp


@wp.struct
class CameraData:
    origin: wp.vec3
    right: wp.vec3  # world direction of camera +X, scaled by tan(half horizontal fov)
    up: wp.vec3  # world direction of camera +Y, scaled by tan(half vertical fov)
    forward: wp.vec3  # world direction of camera -Z (unit)
    near: float
    far: float


@wp.func
def camera_ray_dir(cam: CameraData, x: float, y: float, width: int, height: int) -> wp.vec3:
    """Unit direction through film position (x, y) in pixels; row 0 is the top of the image."""
    sx = 2.0 * x / float(width) - 1.0
    sy = 1.0 - 2.0 * y / float(height)
    return wp.normalize(cam.forward + sx * cam.right + sy * cam.up)


def camera_data(camera, width: int, height: int) -> CameraData:
    m = np.asarray(camera.xform, np.float64)
    rot = m[:3, :3]
    # Camera transforms may carry scale; directions only need the orientation.
    x, y, z = (rot[:, i] / max(np.linalg.norm(rot[:, i]), 1e-30) for i in range(3))
    tan_x = 0.5 * camera.horizontal_aperture / camera.focal_length
    tan_y = tan_x * height / width
    c = CameraData()
    c.origin = wp.vec3(*m[:3, 3])
    c.right, c.up, c.forward = wp.vec3(*(x * tan_x)), wp.vec3(*(y * tan_y)), wp.vec3(*(-z))
    c.near, c.far = float(camera.clipping_range[0]), float(camera.clipping_range[1])
    return c
