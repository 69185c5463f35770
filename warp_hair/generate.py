"""Procedural hair on a sphere head, as usd_scenes.Curves and as a USD stage (BasisCurves).

Strands are pinned catmullRom curves, so they pass through every control point, the root
included. Y is up. A straight strand leaves the scalp along the normal and droops towards -Y;
a curly one adds a helix around that path, ramping in from the root.

    python -m warp_hair.generate hair.usda --strands 10000 --style curly
"""

import argparse

import numpy as np

from usd_scenes.scene import Curves


def hair_on_sphere(n_strands: int, head_radius: float = 1.0, length: float = 0.8, style: str = "straight",
                   points: int | None = None, width_root: float = 0.004, width_tip: float = 0.002,
                   curl_radius: float = 0.04, curl_period: float = 0.12, droop: float = 0.9,
                   scalp_angle_deg: float = 100.0, seed: int = 0, path: str = "/World/Hair") -> Curves:
    """N strands rooted on the cap within `scalp_angle_deg` of +Y, `length` long (scene units)."""
    if style not in ("straight", "curly"):
        raise ValueError(f"style must be 'straight' or 'curly', not {style!r}")
    rng = np.random.default_rng(seed)
    k = points or (10 if style == "straight" else int(np.clip(8 * length / curl_period, 16, 96)))
    # Uniform roots on the spherical cap: cos(polar angle) uniform in [cos(cap), 1].
    cos_t = rng.uniform(np.cos(np.radians(scalp_angle_deg)), 1.0, n_strands)
    phi = rng.uniform(0, 2 * np.pi, n_strands)
    sin_t = np.sqrt(1 - cos_t**2)
    normal = np.stack([sin_t * np.cos(phi), cos_t, sin_t * np.sin(phi)], 1)
    s = np.linspace(0.0, 1.0, k)  # arc-length fraction along the strand
    down = np.array([0.0, -1.0, 0.0])
    w = (droop * s**1.5)[None, :, None]
    direction = (1 - w) * normal[:, None, :] + w * down
    direction /= np.linalg.norm(direction, axis=2, keepdims=True)
    step = length / (k - 1)
    floor = head_radius + 2 * width_root
    pts = np.empty((n_strands, k, 3))
    pts[:, 0] = head_radius * normal
    for j in range(1, k):  # walk the strand; near the scalp, slide along it instead of into it
        p, dj = pts[:, j - 1], direction[:, j - 1]
        radial = p / np.linalg.norm(p, axis=1, keepdims=True)
        near = (np.linalg.norm(p, axis=1) < floor + step)[:, None]
        inward = np.minimum(np.sum(dj * radial, axis=1, keepdims=True), 0.0)
        dj = dj - near * inward * radial
        pts[:, j] = p + step * dj / np.linalg.norm(dj, axis=1, keepdims=True)
    if style == "curly":
        b1 = np.cross(direction, rng.normal(size=(n_strands, 1, 3)))
        b1 /= np.linalg.norm(b1, axis=2, keepdims=True)
        b2 = np.cross(direction, b1)
        ang = 2 * np.pi * (s * length / curl_period)[None, :, None] + rng.uniform(0, 2 * np.pi, (n_strands, 1, 1))
        ramp = np.minimum(s / 0.15, 1.0)[None, :, None]  # no helix at the root itself
        pts += curl_radius * ramp * (np.cos(ang) * b1 + np.sin(ang) * b2)
    # The helix may still dip into the head: push those points back out.
    r = np.linalg.norm(pts[:, 1:], axis=2, keepdims=True)
    pts[:, 1:] *= np.where(r < floor, floor / np.maximum(r, 1e-9), 1.0)
    widths = np.tile(np.linspace(width_root, width_tip, k), n_strands)
    return Curves(path=path, points=pts.reshape(-1, 3).astype(np.float32),
                  vertex_counts=np.full(n_strands, k, np.int32), widths=widths.astype(np.float32),
                  curve_type="cubic", basis="catmullRom", wrap="pinned")


def _uv_sphere(radius, n_lat=32, n_lon=64):
    lat = np.linspace(0, np.pi, n_lat + 1)
    lon = np.linspace(0, 2 * np.pi, n_lon, endpoint=False)
    la, lo = np.meshgrid(lat, lon, indexing="ij")
    p = radius * np.stack([np.sin(la) * np.cos(lo), np.cos(la), np.sin(la) * np.sin(lo)], -1).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(n_lat), np.arange(n_lon), indexing="ij")
    a, b = i * n_lon + j, i * n_lon + (j + 1) % n_lon
    quads = np.stack([a, a + n_lon, b + n_lon, b], -1).reshape(-1, 4)  # counter-clockwise seen from outside
    return p, quads


def write_hair_usd(path: str, curves: Curves, head_radius: float | None = 1.0, hair_inputs: dict | None = None,
                   camera: bool = True, dome_radiance: float | None = 1.0, meters_per_unit: float = 0.1) -> None:
    """Write `curves` as a BasisCurves prim bound to a warp:hair material, plus optionally a
    sphere-mesh head (UsdPreviewSurface), a camera looking at it along -Z and a constant dome."""
    from pxr import Gf, Sdf, Usd, UsdGeom, UsdLux, UsdShade, Vt

    stage = Usd.Stage.CreateNew(path)
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, meters_per_unit)
    stage.SetDefaultPrim(UsdGeom.Xform.Define(stage, "/World").GetPrim())

    hair = UsdGeom.BasisCurves.Define(stage, curves.path)
    hair.CreateTypeAttr(curves.curve_type)
    hair.CreateBasisAttr(curves.basis)
    hair.CreateWrapAttr(curves.wrap)
    hair.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(np.asarray(curves.points, np.float32)))
    hair.CreateCurveVertexCountsAttr(Vt.IntArray.FromNumpy(np.asarray(curves.vertex_counts, np.int32)))
    hair.CreateWidthsAttr(Vt.FloatArray.FromNumpy(np.asarray(curves.widths, np.float32)))
    hair.SetWidthsInterpolation(UsdGeom.Tokens.vertex if len(curves.widths) > 1 else UsdGeom.Tokens.constant)

    mat = UsdShade.Material.Define(stage, "/World/Looks/Hair")
    sh = UsdShade.Shader.Define(stage, "/World/Looks/Hair/Shader")
    sh.CreateIdAttr("warp:hair")
    for name, value in {"eumelanin": 1.3, "pheomelanin": 0.0, "beta_m": 0.3, "beta_n": 0.3, "alpha": 2.0,
                        "eta": 1.55, **(hair_inputs or {})}.items():
        if name in ("sigma_a", "color"):
            sh.CreateInput(name, Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(*np.broadcast_to(value, 3)))
        else:
            sh.CreateInput(name, Sdf.ValueTypeNames.Float).Set(float(value))
    mat.CreateSurfaceOutput().ConnectToSource(sh.ConnectableAPI(), "surface")
    UsdShade.MaterialBindingAPI.Apply(hair.GetPrim()).Bind(mat)

    if head_radius:
        p, quads = _uv_sphere(head_radius)
        head = UsdGeom.Mesh.Define(stage, "/World/Head")
        head.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(p.astype(np.float32)))
        head.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(np.full(len(quads), 4, np.int32)))
        head.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(quads.reshape(-1).astype(np.int32)))
        skin = UsdShade.Material.Define(stage, "/World/Looks/Skin")
        ps = UsdShade.Shader.Define(stage, "/World/Looks/Skin/Shader")
        ps.CreateIdAttr("UsdPreviewSurface")
        ps.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(0.6, 0.45, 0.38))
        ps.CreateInput("roughness", Sdf.ValueTypeNames.Float).Set(0.6)
        skin.CreateSurfaceOutput().ConnectToSource(ps.ConnectableAPI(), "surface")
        UsdShade.MaterialBindingAPI.Apply(head.GetPrim()).Bind(skin)
    if camera:
        lo, hi = curves.points.min(0), curves.points.max(0)
        centre, extent = 0.5 * (lo + hi), float(np.max(hi - lo))
        cam = UsdGeom.Camera.Define(stage, "/World/Camera")
        cam.CreateFocalLengthAttr(50.0)
        cam.AddTranslateOp().Set(Gf.Vec3d(float(centre[0]), float(centre[1]), float(hi[2] + 2.6 * extent)))
    if dome_radiance is not None:
        dome = UsdLux.DomeLight.Define(stage, "/World/Dome")
        dome.CreateIntensityAttr(float(dome_radiance))
    stage.GetRootLayer().Save()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("output", help="USD file to write (.usda / .usdc)")
    ap.add_argument("--strands", type=int, default=1000)
    ap.add_argument("--style", choices=["straight", "curly"], default="straight")
    ap.add_argument("--length", type=float, default=0.8)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    curves = hair_on_sphere(args.strands, length=args.length, style=args.style, seed=args.seed)
    write_hair_usd(args.output, curves)
    print(f"wrote {args.output}: {args.strands} {args.style} strands, {len(curves.points)} control points")


if __name__ == "__main__":
    main()
