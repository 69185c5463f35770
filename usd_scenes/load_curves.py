"""UsdGeom.BasisCurves -> Curves (kept for warp_hair).

Widths: constant stays (1,); vertex is (V,); uniform (one per curve) is repeated over the
curve's vertices; varying (one per segment end, i.e. per curve n_segments + 1 values) is
resampled linearly over each curve's vertices. No authored widths means 1 scene unit
(Hydra's default). Widths are scaled by the cube root of the world transform's |det|.
"""

from __future__ import annotations

import numpy as np
from pxr import Usd, UsdGeom

from .load_util import Ctx, check_finite, transform_points, world_matrix
from .scene import Curves


def _varying_count(n: int, ctype: str, basis: str, wrap: str) -> int:
    """Number of segment ends of one curve with n vertices (UsdGeomBasisCurves rules)."""
    if ctype == "linear":
        return n
    if basis == "bezier":
        return (n - 4) // 3 + 2
    return n if wrap == "pinned" else n - 2


def _widths(ctx: Ctx, prim: Usd.Prim, curves: UsdGeom.BasisCurves, counts: np.ndarray,
            ctype: str, basis: str, wrap: str) -> np.ndarray:
    attr = curves.GetWidthsAttr()
    w = np.asarray(ctx.get(attr, []), dtype=np.float64)
    if len(w) == 0:
        return np.ones(1, np.float32)
    check_finite(ctx, prim, "widths", w)
    if np.any(w < 0):
        raise ctx.error(prim, "widths", "widths must be >= 0")
    interp = curves.GetWidthsInterpolation()
    total = int(counts.sum())
    if interp == "constant":
        return w[:1].astype(np.float32)
    if interp == "vertex":
        need = total
    elif interp == "uniform":
        need = len(counts)
    elif interp == "varying":
        need = sum(_varying_count(int(n), ctype, basis, wrap) for n in counts)
    else:
        raise ctx.error(prim, "widths", f"unsupported interpolation {interp!r}")
    if len(w) != need:
        raise ctx.error(prim, "widths", f"{interp} widths need {need} values, got {len(w)}")
    if interp == "vertex":
        return w.astype(np.float32)
    if interp == "uniform":
        return np.repeat(w, counts).astype(np.float32)
    out, at = [], 0
    for n in counts:
        k = _varying_count(int(n), ctype, basis, wrap)
        src = w[at:at + k]
        at += k
        out.append(np.interp(np.linspace(0, 1, int(n)), np.linspace(0, 1, k), src) if k > 1
                   else np.full(int(n), src[0]))
    return np.concatenate(out).astype(np.float32)


def load_curves(ctx: Ctx, prim: Usd.Prim, material: int) -> Curves:
    curves = UsdGeom.BasisCurves(prim)
    points = np.asarray(ctx.get(curves.GetPointsAttr(), []), dtype=np.float64).reshape(-1, 3)
    check_finite(ctx, prim, "points", points)
    counts = np.asarray(ctx.get(curves.GetCurveVertexCountsAttr(), []), dtype=np.int64)
    ctype = str(ctx.get(curves.GetTypeAttr(), "cubic"))
    basis = str(ctx.get(curves.GetBasisAttr(), "bezier"))
    wrap = str(ctx.get(curves.GetWrapAttr(), "nonperiodic"))
    if counts.sum() != len(points):
        raise ctx.error(prim, "curveVertexCounts",
                        f"counts sum to {counts.sum()} but there are {len(points)} points")
    min_n = 2 if ctype == "linear" else 4
    if np.any(counts < min_n):
        raise ctx.error(prim, "curveVertexCounts", f"a {ctype} curve needs >= {min_n} vertices")
    if wrap == "periodic":
        raise ctx.error(prim, "wrap", "periodic curves are not supported")
    widths = _widths(ctx, prim, curves, counts, ctype, basis, wrap)
    world_points, world_widths = curves_to_world(ctx, prim, points, widths)
    return Curves(path=str(prim.GetPath()), points=world_points, vertex_counts=counts.astype(np.int32),
                  widths=world_widths, curve_type=ctype, basis=basis, wrap=wrap, material=material)


def curves_to_world(ctx: Ctx, prim: Usd.Prim, points: np.ndarray, widths: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Local control points and widths to world space (widths by the cube root of |det|)."""
    m = world_matrix(ctx, prim)
    scale = abs(np.linalg.det(m[:3, :3])) ** (1.0 / 3.0)
    return transform_points(m, points), (widths * scale).astype(np.float32)
