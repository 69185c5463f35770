"""LTC-only device data, built from a Scene and its DeviceScene (device.py stays generic).

Per light: a bounding sphere for the horizon cull. Per mesh light: a MeshEdges of the welded
mesh and whether it may be integrated by its silhouette loop (`convex`) or must be integrated
triangle by triangle. Convex here means closed, one sphere-like piece (Euler characteristic 2),
outward-wound and locally convex at every edge; for a closed connected surface local
convexity implies global convexity, so the check is O(edges).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import warp as wp

from usd_scenes.device import DeviceScene
from usd_scenes.scene import LightKind, Scene
from .silhouette import MeshEdges, build_mesh_edges

CONVEX_TOL = 1.0e-5  # plane distance tolerance, relative to the mesh's extent


@wp.struct
class MeshLight:
    edges: MeshEdges
    convex: int  # 1: silhouette loop; 0: front-facing triangles one by one
    two_sided: int  # open meshes only: also integrate back faces (a closed one hides them)


@wp.struct
class LtcData:
    bound: wp.array[wp.vec4]  # per light: bounding sphere (centre, radius), for the horizon cull
    mesh_slot: wp.array[int]  # per light: index into mesh_lights, or -1
    mesh_lights: wp.array[MeshLight]
    ratio: wp.int32  # 1: specular terms take warp_ltc.ltc_ratio's correction (the default); 0: plain LTC. The host
    # picks the kernel compiled for it (camera_kernel.camera_funcs); no kernel reads it


@dataclass
class LtcScene:
    data: LtcData
    convex: list[bool]  # per mesh light, in slot order
    keep: list = field(default_factory=list)  # the MeshEdges arrays referenced by data
    stats: dict = field(default_factory=dict)


def parse_ltc_ratio(value) -> int:
    """RenderOptions.extra["ltc_ratio"] (True by default): the specular ratio correction on or off."""
    if isinstance(value, str):
        if value.lower() not in ("on", "off", "true", "false", "1", "0"):
            raise ValueError(f"ltc_ratio: {value!r} is not on or off")
        return int(value.lower() in ("on", "true", "1"))
    return int(bool(value))


def weld(points: np.ndarray, triangles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Merge bit-identical points (meshes split at UV or normal seams) and drop the triangles
    that collapse, so that adjacency sees one closed surface."""
    pts, inv = np.unique(np.asarray(points, np.float32), axis=0, return_inverse=True)
    tri = inv.ravel()[np.asarray(triangles, np.int64)].astype(np.int32)
    keep = (tri[:, 0] != tri[:, 1]) & (tri[:, 1] != tri[:, 2]) & (tri[:, 2] != tri[:, 0])
    tri = tri[keep]
    pts64 = pts.astype(np.float64)
    area2 = np.linalg.norm(np.cross(pts64[tri[:, 1]] - pts64[tri[:, 0]], pts64[tri[:, 2]] - pts64[tri[:, 0]]), axis=1)
    return pts, tri[area2 > 0]


def is_convex(points: np.ndarray, triangles: np.ndarray, edges: MeshEdges) -> bool:
    """Closed, Euler characteristic 2, positive volume and no reflex edge (see module doc)."""
    faces = edges.edge_faces.numpy()
    if len(faces) == 0 or np.any(faces < 0):
        return False
    used = np.unique(triangles)
    if len(used) - len(faces) + len(triangles) != 2:
        return False
    p = points.astype(np.float64)
    a, b, c = p[triangles[:, 0]], p[triangles[:, 1]], p[triangles[:, 2]]
    if np.sum(np.einsum("ij,ij->i", a, np.cross(b, c))) <= 0.0:
        return False  # inward-wound: its front faces are the inside
    n = np.cross(b - a, c - a)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    # The vertex of face 1 opposite the edge must not lie in front of face 0's plane.
    t1 = triangles[faces[:, 1]]
    ev = edges.edge_verts.numpy()
    opp = t1.sum(1) - ev.sum(1)
    height = np.einsum("ij,ij->i", n[faces[:, 0]], p[opp] - a[faces[:, 0]])
    extent = float(np.max(p.max(0) - p.min(0)))
    return bool(np.all(height <= CONVEX_TOL * extent))


def _triangle_edges(points: np.ndarray, triangles: np.ndarray, device) -> MeshEdges:
    """A MeshEdges with faces only, for meshes without manifold adjacency (per-triangle use)."""
    m = MeshEdges()
    p = points.astype(np.float32)
    a, b, c = p[triangles[:, 0]], p[triangles[:, 1]], p[triangles[:, 2]]
    n = np.cross(b - a, c - a)
    arr = lambda x, dt: wp.array(np.ascontiguousarray(x), dtype=dt, device=device)  # noqa: E731
    m.points, m.triangles = arr(p, wp.vec3), arr(triangles, wp.vec3i)
    m.face_normal, m.face_offset = arr(n, wp.vec3), arr(np.sum(n * a, 1), float)
    m.edge_verts, m.edge_faces = arr(np.zeros((1, 2), np.int32), wp.vec2i), arr(-np.ones((1, 2), np.int32), wp.vec2i)
    m.vert_edge_start, m.vert_edges = arr(np.zeros(2, np.int32), int), arr(np.zeros(1, np.int32), int)
    return m


def _mesh_light(scene: Scene, light, device, force_triangles: bool) -> tuple[MeshLight, bool, np.ndarray]:
    mesh = scene.meshes[light.mesh]
    pts, tri = weld(mesh.points, mesh.triangles)
    try:
        edges = build_mesh_edges(pts, tri, device)
        convex = is_convex(pts, tri, edges)
        closed = bool(np.all(edges.edge_faces.numpy() >= 0))
    except ValueError:  # non-manifold or inconsistently wound: triangles only
        edges, convex, closed = _triangle_edges(pts, tri, device), False, False
    ml = MeshLight()
    ml.edges = edges
    ml.convex = int(convex and not force_triangles)
    ml.two_sided = int(light.two_sided and not closed)
    return ml, convex, pts


def _bound(light, mesh_points: np.ndarray | None) -> np.ndarray:
    c = np.asarray(light.xform, np.float64)[:3, 3]
    k = light.kind
    if k == LightKind.RECT:
        r = 0.5 * np.hypot(light.width, light.height)
    elif k in (LightKind.DISK, LightKind.SPHERE):
        r = light.radius
    elif k == LightKind.CYLINDER:
        r = np.hypot(0.5 * light.length, light.radius)
    elif k == LightKind.MESH:
        p = mesh_points.astype(np.float64)
        c = 0.5 * (p.min(0) + p.max(0))
        r = float(np.max(np.linalg.norm(p - c, axis=1)))
    else:  # DOME: never culled (and never integrated)
        r = np.inf
    # Grow by float32 rounding so that the cull never drops a light that touches the horizon.
    return np.array([*c, r * (1 + 1e-5) + 1e-6 * np.abs(c).max()], np.float32)


def build(scene: Scene, dscene: DeviceScene, force_triangles: bool = False) -> LtcScene:
    """LtcData for `scene` on dscene's device. force_triangles integrates every mesh light
    triangle by triangle (the reference for the silhouette path, and its measured fallback)."""
    device = dscene.device
    bounds, slots, mls, convex = [], [], [], []
    for light in scene.lights:
        pts = None
        slot = -1
        if light.kind == LightKind.MESH:
            ml, cvx, pts = _mesh_light(scene, light, device, force_triangles)
            slot = len(mls)
            mls.append(ml)
            convex.append(cvx)
        bounds.append(_bound(light, pts))
        slots.append(slot)
    d = LtcData()
    d.bound = wp.array(np.asarray(bounds or np.zeros((1, 4)), np.float32), dtype=wp.vec4, device=device)
    d.mesh_slot = wp.array(np.asarray(slots or [-1], np.int32), dtype=int, device=device)
    d.mesh_lights = wp.array(mls or [MeshLight()], dtype=MeshLight, device=device)
    d.ratio = 1
    stats = {"mesh_lights_silhouette": sum(m.convex for m in mls),
             "mesh_lights_per_triangle": len(mls) - sum(m.convex for m in mls)}
    return LtcScene(d, convex, keep=mls, stats=stats)
