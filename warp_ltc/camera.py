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


# Threads walk the image in TILE_W x TILE_H tiles, one warp per tile, so that a warp's rays
# leave neighbouring pixels of a square patch (coherent BVH traversal) rather than a 32-pixel
# run of one row.
TILE_W = wp.constant(8)
TILE_H = wp.constant(4)


@wp.func
def tile_pixel(tid: int, width: int, height: int) -> int:
    """The pixel (row-major index) thread tid shades, or -1 past the image's edge."""
    tiles_x = (width + TILE_W - 1) // TILE_W
    tile = tid // (TILE_W * TILE_H)
    k = tid % (TILE_W * TILE_H)
    px = (tile % tiles_x) * TILE_W + k % TILE_W
    py = (tile // tiles_x) * TILE_H + k // TILE_W
    if px >= width or py >= height:
        return -1
    return py * width + px


def tiled_launch_dim(width: int, height: int) -> int:
    """Threads for tile_pixel to cover a width x height image."""
    tw, th = int(TILE_W), int(TILE_H)
    return ((width + tw - 1) // tw) * tw * ((height + th - 1) // th) * th
