"""UsdProc.GenerativeProcedural -> Curves: hair grown at load time (kept for warp_hair).

Dense hair is tens of MB of control points, so a bundled dense scene stores the recipe, not the
strands: a GenerativeProcedural prim whose `proceduralSystem` is "warpPbrHair" and whose
`primvars:warpPbr:*` attributes are the arguments of warp_hair.generate.hair_on_sphere. The
same recipe gives the same strands bit for bit (numpy's seeded generator). Its material binding
and world transform apply as on a BasisCurves prim. Other procedural systems are not ours:
the loader lists them as skipped.

    def GenerativeProcedural "Hair" (prepend apiSchemas = ["MaterialBindingAPI"]) {
        token proceduralSystem = "warpPbrHair"
        int primvars:warpPbr:strands = 50000
        token primvars:warpPbr:style = "curly"
        rel material:binding = </World/Looks/Hair>
    }
"""

from __future__ import annotations

import numpy as np
from pxr import Usd, UsdProc

from .load_curves import curves_to_world
from .load_util import Ctx
from .scene import Curves

HAIR_SYSTEM = "warpPbrHair"
MAX_STRANDS = 2_000_000  # ~4 GB of control points at 24 per strand: beyond it, a typo
# name -> (type, default, valid?, what a valid value is); defaults are hair_on_sphere's.
_ARGS = {
    "strands": (int, None, lambda v: 1 <= v <= MAX_STRANDS, f"an int in [1, {MAX_STRANDS}]"),
    "style": (str, "straight", lambda v: v in ("straight", "curly"), "'straight' or 'curly'"),
    "points": (int, 0, lambda v: v == 0 or 4 <= v <= 256, "0 (8 straight, 24 curly) or an int in [4, 256]"),
    "seed": (int, 0, lambda v: v >= 0, "an int >= 0"),
    "headRadius": (float, 1.0, lambda v: 0 < v < 1e6, "a float in (0, 1e6)"),
    "length": (float, 0.8, lambda v: 0 < v < 1e6, "a float in (0, 1e6)"),
    "widthRoot": (float, 0.004, lambda v: 0 < v < 1e3, "a float in (0, 1e3)"),
    "widthTip": (float, 0.002, lambda v: 0 < v < 1e3, "a float in (0, 1e3)"),
}


def is_hair_procedural(ctx: Ctx, prim: Usd.Prim) -> bool:
    return str(ctx.get(UsdProc.GenerativeProcedural(prim).GetProceduralSystemAttr(), "")) == HAIR_SYSTEM


def _arguments(ctx: Ctx, prim: Usd.Prim) -> dict:
    out = {}
    for name, (kind, default, valid, what) in _ARGS.items():
        attr_name = f"primvars:warpPbr:{name}"
        value = ctx.get(prim.GetAttribute(attr_name), default)
        if value is None:
            raise ctx.error(prim, attr_name, f"required by proceduralSystem {HAIR_SYSTEM!r}, not authored")
        try:
            value = kind(value)
            ok = valid(value) and (kind is not float or np.isfinite(value))
        except (TypeError, ValueError):
            ok = False
        if not ok:
            raise ctx.error(prim, attr_name, f"{value!r} is not {what}")
        out[name] = value
    return out


def load_hair_procedural(ctx: Ctx, prim: Usd.Prim, material: int) -> Curves:
    from warp_hair.generate import hair_on_sphere  # numpy only; usd_scenes stays importable alone

    a = _arguments(ctx, prim)
    c = hair_on_sphere(a["strands"], head_radius=a["headRadius"], length=a["length"], style=a["style"],
                       points=a["points"] or (8 if a["style"] == "straight" else 24), width_root=a["widthRoot"],
                       width_tip=a["widthTip"], seed=a["seed"], path=str(prim.GetPath()))
    c.points, c.widths = curves_to_world(ctx, prim, np.asarray(c.points, np.float64), c.widths)
    c.material = material
    return c
