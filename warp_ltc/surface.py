"""Surface interactions: what a path tracer or a shading kernel needs at a mesh hit."""

import warp as wp

from usd_scenes.device import SceneData
from .sampling import basis_from_normal


@wp.struct
class SurfaceHit:
    p: wp.vec3
    ng: wp.vec3  # geometric normal, facing the incoming ray
    ns: wp.vec3  # shading normal, on the side of ng
    t: wp.vec3  # shading tangent (alpha_x direction)
    b: wp.vec3
    tri: int
    front: int  # 1 when the ray hit the face's front (winding) side
    eps: float  # offset for rays spawned from p


@wp.func
def surface_hit(scene: SceneData, o: wp.vec3, d: wp.vec3, dist: float, tri: int, u: float, v: float, n_face: wp.vec3) -> SurfaceHit:
    s = SurfaceHit()
    s.p = o + dist * d
    s.tri = tri
    s.front = wp.where(wp.dot(n_face, d) < 0.0, 1, 0)
    s.ng = wp.where(s.front == 1, n_face, -n_face)
    w = 1.0 - u - v
    k = 3 * tri
    ns = u * scene.corner_normals[k] + v * scene.corner_normals[k + 1] + w * scene.corner_normals[k + 2]
    if wp.length_sq(ns) < 1.0e-20:
        ns = s.ng
    ns = wp.normalize(ns)
    if wp.dot(ns, s.ng) < 0.0:
        ns = -ns
    s.ns = ns
    tg = u * scene.corner_tangents[k] + v * scene.corner_tangents[k + 1] + w * scene.corner_tangents[k + 2]
    tg = tg - wp.dot(tg, ns) * ns
    if wp.length_sq(tg) < 1.0e-12:
        frame = basis_from_normal(ns)
        tg = wp.vec3(frame[0, 0], frame[0, 1], frame[0, 2])
    s.t = wp.normalize(tg)
    s.b = wp.cross(ns, s.t)
    # Absolute term: a few float32 ulps of the hit's coordinates; relative term: scene size.
    pm = wp.max(wp.max(wp.abs(s.p[0]), wp.abs(s.p[1])), wp.abs(s.p[2]))
    s.eps = scene.ray_eps + 2.0e-6 * pm
    return s


@wp.func
def to_local(s: SurfaceHit, w: wp.vec3) -> wp.vec3:
    return wp.vec3(wp.dot(w, s.t), wp.dot(w, s.b), wp.dot(w, s.ns))


@wp.func
def to_world(s: SurfaceHit, w: wp.vec3) -> wp.vec3:
    return w[0] * s.t + w[1] * s.b + w[2] * s.ns


@wp.func
def spawn_origin(s: SurfaceHit) -> wp.vec3:
    """Reflection only: outgoing rays leave on the side of ng."""
    return s.p + s.eps * s.ng
