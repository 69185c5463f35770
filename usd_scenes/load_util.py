"""Shared loader helpers: the evaluation time rule, world transforms and validated reads.

Time rule. Every attribute is read at Usd.TimeCode.Default() when it has an authored default
value. An attribute that has only time samples is read at the stage's startTimeCode when the
stage authors a time-code range, else at its own first time sample. This gives the "rest pose"
of an animated stage instead of USD's fallback (or nothing) at the default time.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np
from pxr import Gf, Usd, UsdGeom

from .errors import SceneError


@dataclass
class Ctx:
    """What every reader needs to read values and to raise located errors."""

    file: str
    stage: Usd.Stage
    skipped: list[str] = field(default_factory=list)

    def error(self, prim: Usd.Prim | str, attribute: str, message: str) -> SceneError:
        path = prim if isinstance(prim, str) else str(prim.GetPath())
        return SceneError(self.file, path, attribute, message)

    def time_for(self, attr: Usd.Attribute) -> Usd.TimeCode:
        default = Usd.TimeCode.Default()
        if attr.GetResolveInfo(default).GetSource() == Usd.ResolveInfoSourceDefault:
            return default
        if attr.GetNumTimeSamples() == 0:
            return default  # fallback value (or nothing authored)
        if self.stage.HasAuthoredTimeCodeRange():
            return Usd.TimeCode(self.stage.GetStartTimeCode())
        return Usd.TimeCode(attr.GetTimeSamples()[0])

    def get(self, attr: Usd.Attribute, fallback=None):
        if not attr or not attr.IsValid():
            return fallback
        value = attr.Get(self.time_for(attr))
        return fallback if value is None else value


def warn(message: str) -> None:
    warnings.warn(message, UserWarning, stacklevel=3)


def _local_matrix(ctx: Ctx, xf: UsdGeom.Xformable) -> Gf.Matrix4d:
    # Each op is evaluated at its own time (see the time rule), so a time-sampled op next to
    # a static one both resolve.
    m = Gf.Matrix4d(1.0)
    for op in xf.GetOrderedXformOps():
        m = op.GetOpTransform(ctx.time_for(op.GetAttr())) * m
    return m


def world_matrix(ctx: Ctx, prim: Usd.Prim) -> np.ndarray:
    """(4, 4) float64 local-to-world, column vectors (p_w = M @ p_l)."""
    m = Gf.Matrix4d(1.0)
    p = prim
    while p and not p.IsPseudoRoot():
        xf = UsdGeom.Xformable(p)
        if xf:
            # USD matrices act on row vectors, so a child's op precedes its parent's.
            m = m * _local_matrix(ctx, xf)
            if xf.GetResetXformStack():
                break
        p = p.GetParent()
    out = np.array(m, dtype=np.float64).T
    if not np.all(np.isfinite(out)):
        raise ctx.error(prim, "xformOpOrder", "world transform is not finite")
    return out


@dataclass
class Rigid:
    """A world matrix split into a rigid part and the per-axis scale factored out of it."""

    xform: np.ndarray  # (4, 4) float32 rotation + translation
    scale: np.ndarray  # (3,) world length of the local X, Y, Z unit vectors
    sheared: bool
    mirrored: bool


def split_rigid(m: np.ndarray) -> Rigid:
    lin = m[:3, :3]
    scale = np.linalg.norm(lin, axis=0)
    if np.any(scale < 1e-12):
        raise ValueError("degenerate (zero-scale) transform")
    cols = lin / scale
    sheared = bool(np.max(np.abs(cols.T @ cols - np.eye(3))) > 1e-4)
    # Gram-Schmidt keeps X exactly, then Y, then Z: the closest rigid frame for small shear.
    x = cols[:, 0]
    y = cols[:, 1] - x * (x @ cols[:, 1])
    y /= np.linalg.norm(y)
    mirrored = bool(np.linalg.det(lin) < 0)
    # A mirror flips which side a light faces; keep that side (local Z as authored) and flip
    # local X instead: every UsdLux shape is symmetric in X. cross(-x, y) is the authored Z.
    if mirrored:
        x = -x
    rot = np.stack([x, y, np.cross(x, y)], axis=1)
    out = np.eye(4)
    out[:3, :3] = rot
    out[:3, 3] = m[:3, 3]
    return Rigid(out.astype(np.float32), scale, sheared, mirrored)


def check_finite(ctx: Ctx, prim: Usd.Prim, attribute: str, values: np.ndarray) -> None:
    bad = ~np.isfinite(values)
    if np.any(bad):
        first = int(np.argwhere(bad.reshape(len(values), -1).any(axis=1))[0][0])
        raise ctx.error(prim, attribute, f"non-finite value (NaN/Inf) at element {first}")


def transform_points(m: np.ndarray, p: np.ndarray) -> np.ndarray:
    return (p @ m[:3, :3].T + m[:3, 3]).astype(np.float32)


def transform_dirs(lin: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Apply a 3x3 linear map to direction rows and renormalise (zero rows stay zero)."""
    out = v @ lin.T
    n = np.linalg.norm(out, axis=-1, keepdims=True)
    return (out / np.where(n > 0, n, 1.0)).astype(np.float32)
