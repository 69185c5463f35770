"""UsdGeom.Mesh -> Mesh: validation, triangulation, per-corner primvars, world space.

Triangulation is a fan from each face's first vertex, which is exact for convex faces (the
common case); concave faces are not re-triangulated. Faces listed in holeIndices are dropped.
The control cage is used as is (no subdivision). leftHanded orientation, and a mirroring world
transform, reverse the winding so that the geometric normal cross(p1 - p0, p2 - p0) always
faces the side USD calls the front.
"""

from __future__ import annotations

import numpy as np
from pxr import Usd, UsdGeom, UsdShade

from .load_util import Ctx, check_finite, transform_dirs, transform_points, world_matrix
from .scene import Mesh


def _topology(ctx: Ctx, prim: Usd.Prim, mesh: UsdGeom.Mesh, n_points: int):
    counts = np.asarray(ctx.get(mesh.GetFaceVertexCountsAttr(), []), dtype=np.int64)
    indices = np.asarray(ctx.get(mesh.GetFaceVertexIndicesAttr(), []), dtype=np.int64)
    if np.any(counts < 3):
        bad = int(np.argwhere(counts < 3)[0][0])
        raise ctx.error(prim, "faceVertexCounts", f"face {bad} has {counts[bad]} vertices (< 3)")
    if counts.sum() != len(indices):
        raise ctx.error(prim, "faceVertexCounts",
                        f"face vertex counts sum to {counts.sum()} but faceVertexIndices has "
                        f"{len(indices)} entries")
    out = (indices < 0) | (indices >= n_points)
    if np.any(out):
        bad = int(np.argwhere(out)[0][0])
        raise ctx.error(prim, "faceVertexIndices",
                        f"index {indices[bad]} at position {bad} is out of range [0, {n_points})")
    return counts, indices


def _fan(counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per triangle: its three face-vertex (corner) positions, and the face it comes from."""
    n_tri = counts - 2
    face = np.repeat(np.arange(len(counts)), n_tri)
    start = np.repeat(np.cumsum(counts) - counts, n_tri)
    # k-th triangle of a face: corners (0, k + 1, k + 2)
    k = np.arange(n_tri.sum()) - np.repeat(np.cumsum(n_tri) - n_tri, n_tri)
    corners = np.stack([start, start + k + 1, start + k + 2], axis=1)
    return corners, face


def corner_values(ctx: Ctx, prim: Usd.Prim, name: str, values: np.ndarray, interp: str,
                  corners: np.ndarray, face: np.ndarray, indices: np.ndarray) -> np.ndarray:
    """Expand a flattened primvar to (T, 3, k) triangle-corner values."""
    n_points = int(indices.max()) + 1 if len(indices) else 0
    need = {"constant": 1, "uniform": int(face.max()) + 1 if len(face) else 0,
            "vertex": n_points, "varying": n_points, "faceVarying": len(indices)}
    if interp not in need:
        raise ctx.error(prim, name, f"unsupported interpolation {interp!r}")
    # Extra vertex values beyond the highest index used are legal; too few are not.
    if len(values) < need[interp]:
        raise ctx.error(prim, name, f"{interp} primvar has {len(values)} values, needs "
                        f"{need[interp]}")
    if interp == "constant":
        return np.broadcast_to(values[0], corners.shape + values.shape[1:]).copy()
    if interp == "uniform":
        return np.repeat(values[face][:, None], 3, axis=1)
    if interp == "faceVarying":
        return values[corners]
    return values[indices[corners]]


def _primvar(ctx: Ctx, prim: Usd.Prim, name: str, topo) -> np.ndarray | None:
    pv = UsdGeom.PrimvarsAPI(prim).GetPrimvar(name)
    if not pv or not pv.HasAuthoredValue():
        return None
    values = pv.ComputeFlattened(ctx.time_for(pv.GetAttr()))
    if values is None or len(values) == 0:
        return None
    values = np.asarray(values, dtype=np.float64)
    check_finite(ctx, prim, pv.GetAttr().GetName(), values)
    return corner_values(ctx, prim, pv.GetAttr().GetName(), values, pv.GetInterpolation(), *topo)


def _normals(ctx: Ctx, prim: Usd.Prim, mesh: UsdGeom.Mesh, topo) -> np.ndarray | None:
    # primvars:normals wins over the normals attribute, as in UsdGeomPointBased.
    got = _primvar(ctx, prim, "normals", topo)
    if got is not None:
        return got
    attr = mesh.GetNormalsAttr()
    if not attr.HasAuthoredValue():
        return None
    values = np.asarray(ctx.get(attr, []), dtype=np.float64)
    if len(values) == 0:
        return None
    check_finite(ctx, prim, "normals", values)
    return corner_values(ctx, prim, "normals", values, mesh.GetNormalsInterpolation(), *topo)


def _uvs(ctx: Ctx, prim: Usd.Prim, topo) -> np.ndarray | None:
    api = UsdGeom.PrimvarsAPI(prim)
    names = ["st", "uv", "st0", "UVMap"]
    names += [pv.GetPrimvarName() for pv in api.GetPrimvarsWithValues()
              if pv.GetTypeName().role == "TextureCoordinate"]
    for name in names:
        if api.HasPrimvar(name):
            got = _primvar(ctx, prim, str(name), topo)
            if got is not None:
                return got[..., :2]
    return None


def face_materials(prim: Usd.Prim, n_faces: int, material_of) -> np.ndarray:
    """Per-face material index: the mesh's binding, overridden by GeomSubset bindings."""
    ids = np.full(n_faces, material_of(prim), dtype=np.int64)
    for subset in UsdShade.MaterialBindingAPI(prim).GetMaterialBindSubsets():
        faces = np.asarray(subset.GetIndicesAttr().Get() or [], dtype=np.int64)
        faces = faces[(faces >= 0) & (faces < n_faces)]
        ids[faces] = material_of(subset.GetPrim())
    return ids


def load_mesh(ctx: Ctx, prim: Usd.Prim, material_of) -> list[Mesh]:
    """One Mesh per distinct bound material (GeomSubsets split a USD mesh)."""
    mesh = UsdGeom.Mesh(prim)
    points = np.asarray(ctx.get(mesh.GetPointsAttr(), []), dtype=np.float64).reshape(-1, 3)
    check_finite(ctx, prim, "points", points)
    counts, indices = _topology(ctx, prim, mesh, len(points))
    if len(counts) == 0:
        return []
    corners, face = _fan(counts)
    topo = (corners, face, indices)
    normals = _normals(ctx, prim, mesh, topo)
    tangents = _primvar(ctx, prim, "tangents", topo)
    uvs = _uvs(ctx, prim, topo)

    holes = np.asarray(ctx.get(mesh.GetHoleIndicesAttr(), []), dtype=np.int64)
    keep = ~np.isin(face, holes)

    m = world_matrix(ctx, prim)
    lin = m[:3, :3]
    flip = (ctx.get(mesh.GetOrientationAttr(), "rightHanded") == "leftHanded") != (
        np.linalg.det(lin) < 0)
    order = [0, 2, 1] if flip else [0, 1, 2]
    world_pts = transform_points(m, points)
    normal_map = np.linalg.inv(lin).T  # normals transform by the inverse transpose

    mats = face_materials(prim, len(counts), material_of)[face]
    out = []
    for mat in np.unique(mats[keep]):
        sel = keep & (mats == mat)
        tri = indices[corners[sel]][:, order]
        used, remap = np.unique(tri, return_inverse=True)
        path = str(prim.GetPath()) if len(out) == 0 else f"{prim.GetPath()}#{len(out)}"
        out.append(Mesh(
            path=path,
            points=world_pts[used],
            triangles=remap.reshape(-1, 3).astype(np.int32),
            material=int(mat),
            normals=None if normals is None else transform_dirs(normal_map, normals[sel][:, order]),
            tangents=None if tangents is None else transform_dirs(lin, tangents[sel][:, order]),
            uvs=None if uvs is None else uvs[sel][:, order].astype(np.float32),
        ))
    return out


def mesh_area(mesh: Mesh) -> float:
    p = mesh.points.astype(np.float64)[mesh.triangles]
    return float(0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1).sum())
