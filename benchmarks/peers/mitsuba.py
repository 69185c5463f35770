"""usd_scenes.Scene -> Mitsuba 3 scene dict, as faithful as Mitsuba's plugins allow.

What maps exactly:
- Camera: `perspective`, horizontal fit (fov_axis x), clip range; USD looks along -Z with +X
  right, Mitsuba along +Z with +X left, so to_world = camera xform @ diag(-1, 1, -1).
  `hdrfilm` with a `box` filter (radius 0.5: samples uniform over the pixel, as ours).
- Meshes: unwelded per corner, with our per-corner normals. Mitsuba's shading tangent is
  dP/du Gram-Schmidt'ed against the shading normal, ours is the interpolated corner tangent
  Gram-Schmidt'ed the same way; we write per-triangle UVs whose dP/du is the triangle's mean
  corner tangent (exact where a triangle's corner tangents agree, as on every bundled mesh).
- Lights: rectangle ([-1,1]^2, emits along +Z) and disk get to_world = xform @ scale and
  flip_normals (UsdLux emits towards -Z); two-sided ones get a second, unflipped copy.
  Sphere and cylinder (Mitsuba's runs along local Z, so p0/p1 are given) emit outwards.
  Dome: `constant`, or `envmap` with to_world = dome rotation (Mitsuba's lat-long convention
  equals warp_ltc.emitters.dome_uv; checked numerically). Emissive meshes: `area` emitter.
- Lambert (F0 = 0): `diffuse`. Pure GGX (diffuse 0): `principled` with metallic = 1, whose
  Fresnel is exactly Schlick(base_color = F0) and whose roughness/anisotropic map back to our
  alpha_x/alpha_y by Burley's formula (Mitsuba's GGX D, VNDF sampling).
- Diffuse + GGX: Mitsuba has no "add" BSDF and blendbsdf cannot double components (RGB
  reflectances must be <= 1), so `warp_preview` below sums Mitsuba's own `diffuse` and
  `principled` lobes; only the sum and the lobe choice are ours.
- Hair: BasisCurves become one 4-point `bsplinecurve` per cubic segment (exact change of
  basis, radii too), linear curves a `linearcurve`, with Mitsuba's `hair` BSDF given sigma_a.

What differs, by design of Mitsuba (kept, not hidden; see tests/test_mitsuba_peer.py):
- Mitsuba's GGX uses the separable Smith G1(wi) G1(wo), ours the height-correlated
  1 / (1 + L(wi) + L(wo)); separable <= correlated, and the ratio is >= 1 / (1 + L(wo)).
- principled clamps alpha to >= 1e-3 (ours 1e-4) and needs alpha_y / alpha_x >= 0.1.
- UsdLux analytic lights are not geometry in our PT; Mitsuba's emitters are shapes that
  occlude (given a black BSDF here, so they do not reflect).
- Our lat-long dome is looked up nearest-texel, Mitsuba's envmap bilinearly; the texture is
  upsampled 8x by replication so the two differ only within 1/16 texel of texel edges.
"""

from __future__ import annotations

import os
import tempfile

import numpy as np

from usd_scenes.scene import LightKind, MaterialKind, Scene

ENVMAP_UPSAMPLE = 8
PRINCIPLED_MIN_ALPHA = 1e-3
BLACK = {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.0, 0.0, 0.0]}}


class Unmappable(ValueError):
    """The scene uses something Mitsuba cannot reproduce faithfully; the peer skips it."""


def rgb(c) -> dict:
    return {"type": "rgb", "value": [float(x) for x in c]}


def _m4(m: np.ndarray):
    import mitsuba as mi

    return mi.ScalarTransform4f(np.asarray(m, np.float64).tolist())


# --- camera and film -------------------------------------------------------------------------


def sensor(scene: Scene, width: int, height: int, spp: int) -> dict:
    cam = scene.camera
    if cam.projection != "perspective":
        raise Unmappable(f"{cam.path}: projection {cam.projection!r} is not mapped")
    m = np.asarray(cam.xform, np.float64).copy()
    m[:3, :3] /= np.linalg.norm(m[:3, :3], axis=0)  # orientation only, as warp_ltc.camera
    fov = np.degrees(2.0 * np.arctan(0.5 * cam.horizontal_aperture / cam.focal_length))
    return {
        "type": "perspective", "fov": float(fov), "fov_axis": "x",
        "near_clip": float(cam.clipping_range[0]), "far_clip": float(cam.clipping_range[1]),
        "to_world": _m4(m @ np.diag([-1.0, 1.0, -1.0, 1.0])),
        "sampler": {"type": "independent", "sample_count": int(spp)},
        "film": {"type": "hdrfilm", "width": int(width), "height": int(height), "rfilter": {"type": "box"},
                 "pixel_format": "rgb", "component_format": "float32"},
    }


# --- materials -------------------------------------------------------------------------------


def principled_params(ax: float, ay: float) -> tuple[dict, bool]:
    """principled roughness/anisotropic for alphas (Burley: ax = r^2/aspect, ay = r^2 aspect),
    and whether ax < ay, i.e. the tangent must turn 90 degrees to put the larger alpha on it."""
    swap = ay > ax
    a_hi, a_lo = (ay, ax) if swap else (ax, ay)
    if a_lo / a_hi < 0.1 - 1e-6:
        raise Unmappable(f"alpha ratio {a_lo / a_hi:.3f} < 0.1, beyond principled's anisotropy")
    p = {"type": "principled", "metallic": 1.0, "roughness": float(np.sqrt(np.sqrt(a_hi * a_lo)))}
    if a_hi - a_lo > 1e-6 * a_hi:
        p["anisotropic"] = float((1.0 - a_lo / a_hi) / 0.9)
    return p, swap


def bsdf(mat) -> tuple[dict, bool]:
    """(Mitsuba BSDF dict, swap tangent) for a PREVIEW material (None = our default), made
    two-sided: our surfaces shade both faces, Mitsuba's BSDFs are black from behind."""
    b, swap = _one_sided_bsdf(mat)
    return {"type": "twosided", "bsdf": b}, swap


def _one_sided_bsdf(mat) -> tuple[dict, bool]:
    diffuse = np.asarray(mat.diffuse if mat else (0.18,) * 3, np.float64)
    f0 = np.asarray(mat.f0 if mat else (0.04,) * 3, np.float64)
    ax, ay = (mat.alpha_x, mat.alpha_y) if mat else (0.25, 0.25)
    d = {"type": "diffuse", "reflectance": rgb(diffuse)}
    if f0.max() <= 0.0:
        return d, False
    spec, swap = principled_params(ax, ay)
    spec["base_color"] = rgb(f0)
    if diffuse.max() <= 0.0:
        return spec, swap
    return {"type": "warp_preview", "diffuse_lobe": d, "specular_lobe": spec,
            "f0": float(luminance(f0)), "kd": float(luminance(diffuse))}, swap


def luminance(c) -> float:
    return 0.2126 * float(c[0]) + 0.7152 * float(c[1]) + 0.0722 * float(c[2])


def hair_bsdf(mat) -> dict:
    from warp_hair.bsdf import hair_material

    hm = hair_material(mat.hair)
    sa = np.array([hm.sigma_a[0], hm.sigma_a[1], hm.sigma_a[2]], np.float64)
    # Mitsuba's sigma_a is an RGB reflectance-typed input (<= 1); its `scale` multiplies it.
    s = max(1.0, float(sa.max()))
    return {"type": "hair", "sigma_a": rgb(sa / s), "scale": s, "int_ior": float(hm.eta),
            "longitudinal_roughness": float(hm.beta_m), "azimuthal_roughness": float(hm.beta_n),
            "scale_tilt": float(hm.alpha)}


_registered = False


def register_plugins(mi) -> None:
    """`warp_preview`: Mitsuba's diffuse and principled lobes added, as warp_ltc.material."""
    global _registered
    if _registered:
        return
    import drjit as dr

    class WarpPreview(mi.BSDF):
        def __init__(self, props):
            mi.BSDF.__init__(self, props)
            self.d, self.s = props["diffuse_lobe"], props["specular_lobe"]
            self.f0, self.kd = props["f0"], props["kd"]
            self.m_components = [mi.BSDFFlags.DiffuseReflection | mi.BSDFFlags.FrontSide,
                                 mi.BSDFFlags.GlossyReflection | mi.BSDFFlags.FrontSide]
            self.m_flags = self.m_components[0] | self.m_components[1]

        def _ps(self, si):
            # Same lobe choice as warp_ltc.material.specular_probability (luminance shares).
            m = dr.clip(1.0 - mi.Frame3f.cos_theta(si.wi), 0.0, 1.0)
            s = self.f0 + (1.0 - self.f0) * m * m * m * m * m
            return dr.clip(s / (s + self.kd), 0.1, 0.9)

        def eval_pdf(self, ctx, si, wo, active=True):
            ps = self._ps(si)
            vd, pd = self.d.eval_pdf(ctx, si, wo, active)
            vs, pss = self.s.eval_pdf(ctx, si, wo, active)
            return vd + vs, ps * pss + (1.0 - ps) * pd

        def eval(self, ctx, si, wo, active=True):
            return self.eval_pdf(ctx, si, wo, active)[0]

        def pdf(self, ctx, si, wo, active=True):
            return self.eval_pdf(ctx, si, wo, active)[1]

        def sample(self, ctx, si, sample1, sample2, active=True):
            ps = self._ps(si)
            spec = sample1 < ps
            u = dr.select(spec, sample1 / ps, (sample1 - ps) / (1.0 - ps))
            bs_s, _ = self.s.sample(ctx, si, u, sample2, active & spec)
            bs_d, _ = self.d.sample(ctx, si, u, sample2, active & ~spec)
            bs = bs_d
            bs.wo = dr.select(spec, bs_s.wo, bs_d.wo)
            bs.sampled_type = dr.select(spec, bs_s.sampled_type, bs_d.sampled_type)
            bs.sampled_component = dr.select(spec, mi.UInt32(1), mi.UInt32(0))
            value, bs.pdf = self.eval_pdf(ctx, si, bs.wo, active)
            ok = active & (bs.pdf > 0.0)
            return bs, dr.select(ok, value / dr.select(ok, bs.pdf, 1.0), 0.0)

        def traverse(self, callback):
            pass

        def to_string(self):
            return f"WarpPreview[kd={self.kd:.3f}, f0={self.f0:.3f}]"

    mi.register_bsdf("warp_preview", lambda props: WarpPreview(props))
    _registered = True


# --- geometry --------------------------------------------------------------------------------


def mesh_arrays(scene: Scene):
    """Per-mesh corner positions, normals and tangents exactly as our renderers use them."""
    from usd_scenes.device import _mesh_arrays

    pts, tris, _, _, normals, tangents, offsets = _mesh_arrays(scene)
    out = []
    for i, m in enumerate(scene.meshes):
        t0, t1 = offsets[i], offsets[i] + len(m.triangles)
        corners = pts[tris[t0:t1]]  # (T, 3, 3)
        out.append((corners, normals.reshape(-1, 3, 3)[t0:t1], tangents.reshape(-1, 3, 3)[t0:t1]))
    return out


def tangent_uvs(corners: np.ndarray, tangents: np.ndarray, swap: bool) -> np.ndarray:
    """Per-corner UVs whose dP/du is the triangle's mean tangent (its bitangent when swap)."""
    e1, e2 = corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]
    ng = np.cross(e1, e2)
    ng /= np.maximum(np.linalg.norm(ng, axis=1, keepdims=True), 1e-30)
    t = tangents.mean(1)
    t = t - np.sum(t * ng, 1, keepdims=True) * ng
    t /= np.maximum(np.linalg.norm(t, axis=1, keepdims=True), 1e-30)
    b = np.cross(ng, t)
    if swap:
        t, b = b, -t
    rel = corners - corners[:, :1]
    return np.stack([np.einsum("tcj,tj->tc", rel, t), np.einsum("tcj,tj->tc", rel, b)], -1)


def mitsuba_mesh(mi, name: str, corners, normals, uvs, bsdf_obj, emitter=None):
    props = mi.Properties()
    props["bsdf"] = bsdf_obj
    if emitter is not None:
        props["emitter"] = emitter
    n = len(corners)
    mesh = mi.Mesh(name, 3 * n, n, props, has_vertex_normals=normals is not None, has_vertex_texcoords=True)
    p = mi.traverse(mesh)
    p["vertex_positions"] = mi.Float(corners.reshape(-1).astype(np.float32))
    p["faces"] = mi.UInt32(np.arange(3 * n, dtype=np.uint32))
    if normals is not None:
        p["vertex_normals"] = mi.Float(normals.reshape(-1).astype(np.float32))
    p["vertex_texcoords"] = mi.Float(uvs.reshape(-1).astype(np.float32))
    p.update()
    return mesh


def write_curve_file(path: str, strands) -> None:
    """`strands`: (points, 4) arrays or one (curves, points, 4) array, in Mitsuba's curve text format: 'x y z r' rows, curves separated by a blank line.

    Strands of one row count are formatted in one printf per chunk: a million bspline segments
    take seconds this way, against minutes for a Python loop over the values."""
    with open(path, "w") as f:
        k = 0
        while k < len(strands):
            n = len(strands[k])
            e = k
            while e < len(strands) and e - k < 20000 and len(strands[e]) == n:
                e += 1
            block = np.asarray(strands[k:e], np.float64).reshape(-1)
            curve = "%.9g %.9g %.9g %.9g\n" * n
            f.write(("\n" if k else "") + "\n".join([curve] * (e - k)) % tuple(block.tolist()))
            k = e


def curve_files(scene: Scene, folder: str) -> list[tuple[str, str, int]]:
    """(shape type, file, material) per Curves prim; files hold 'x y z r' rows, blank-line separated."""
    from warp_hair.tessellate import TO_BEZIER, _pinned_extend, _segment_windows

    to_bspline = np.linalg.inv(TO_BEZIER["bspline"])  # Bezier -> uniform B-spline controls
    out = []
    for i, c in enumerate(scene.curves):
        pts = np.asarray(c.points, np.float64)
        counts = np.asarray(c.vertex_counts, np.int64)
        w = np.asarray(c.widths, np.float64).reshape(-1)
        if len(w) not in (1, len(pts)):
            raise Unmappable(f"{c.path}: varying widths are not mapped")
        r = np.broadcast_to(0.5 * w, (len(pts),)).copy()
        if c.curve_type == "linear":
            starts = np.cumsum(counts) - counts
            strands = [np.column_stack([pts[s:s + n], r[s:s + n]]) for s, n in zip(starts, counts)]
            kind = "linearcurve"
        else:
            if c.basis not in TO_BEZIER or c.wrap not in ("nonperiodic", "pinned"):
                raise Unmappable(f"{c.path}: basis {c.basis!r} / wrap {c.wrap!r} is not mapped")
            if c.wrap == "pinned" and c.basis != "bezier":
                r, _ = _pinned_extend(r, counts)
                pts, counts = _pinned_extend(pts, counts)
            start, _, _ = _segment_windows(counts, 3 if c.basis == "bezier" else 1)
            win = start[:, None] + np.arange(4)
            m = to_bspline @ TO_BEZIER[c.basis]
            ctrl = np.einsum("ij,sjk->sik", m, pts[win])
            rad = np.maximum(np.einsum("ij,sj->si", m, r[win]), 1e-6)
            strands = np.concatenate([ctrl, rad[..., None]], -1)  # (segments, 4, 4)
            kind = "bsplinecurve"
        path = os.path.join(folder, f"curves{i}.txt")
        write_curve_file(path, strands)
        out.append((kind, path, c.material))
    return out


# --- lights ----------------------------------------------------------------------------------


def area(radiance) -> dict:
    return {"type": "area", "radiance": rgb(radiance)}


def light_shapes(light) -> list[dict]:
    m = np.asarray(light.xform, np.float64)
    if light.kind in (LightKind.RECT, LightKind.DISK):
        sx, sy = (0.5 * light.width, 0.5 * light.height) if light.kind == LightKind.RECT else (light.radius,) * 2
        shape = {"type": "rectangle" if light.kind == LightKind.RECT else "disk",
                 "to_world": _m4(m @ np.diag([sx, sy, 1.0, 1.0])), "bsdf": BLACK, "emitter": area(light.radiance)}
        front = {**shape, "flip_normals": True}  # UsdLux emits towards local -Z
        return [front, shape] if light.two_sided else [front]
    if light.kind == LightKind.SPHERE:
        return [{"type": "sphere", "center": m[:3, 3].tolist(), "radius": float(light.radius), "bsdf": BLACK,
                 "emitter": area(light.radiance)}]
    if light.kind == LightKind.CYLINDER:
        h = 0.5 * light.length * m[:3, 0] / np.linalg.norm(m[:3, 0])
        return [{"type": "cylinder", "p0": (m[:3, 3] - h).tolist(), "p1": (m[:3, 3] + h).tolist(),
                 "radius": float(light.radius), "bsdf": BLACK, "emitter": area(light.radiance)}]
    raise Unmappable(f"{light.path}: light kind {light.kind.name} is not mapped here")


def dome(mi, light) -> dict:
    if light.texture is None:
        return {"type": "constant", "radiance": rgb(light.radiance)}
    tex = np.asarray(light.texture, np.float32) * np.asarray(light.radiance, np.float32)
    tex = np.repeat(np.repeat(tex, ENVMAP_UPSAMPLE, 0), ENVMAP_UPSAMPLE, 1)
    rot = np.eye(4)
    rot[:3, :3] = np.asarray(light.xform, np.float64)[:3, :3]
    return {"type": "envmap", "bitmap": mi.Bitmap(np.ascontiguousarray(tex)), "to_world": _m4(rot)}


# --- scene -----------------------------------------------------------------------------------


def unmappable(scene: Scene) -> list[str]:
    """What the converter would refuse, one line per prim (empty: the scene converts)."""
    problems = [f"{s} (skipped by our loader)" for s in scene.skipped]
    if scene.camera.projection != "perspective":
        problems.append(f"{scene.camera.path}: {scene.camera.projection} camera")
    for m in scene.materials:
        if m.kind == MaterialKind.PREVIEW and max(m.f0) > 0:
            try:
                principled_params(m.alpha_x, m.alpha_y)
            except Unmappable as e:
                problems.append(f"{m.path}: {e}")
    for c in scene.curves:
        if c.curve_type != "linear" and (c.wrap not in ("nonperiodic", "pinned") or
                                         c.basis not in ("bezier", "bspline", "catmullRom")):
            problems.append(f"{c.path}: basis {c.basis} / wrap {c.wrap}")
    return problems


def convert(scene: Scene, width: int, height: int, spp: int = 16, max_depth: int = 1) -> dict:
    """The Mitsuba scene dict; `max_depth` is ours (1 = direct), Mitsuba's is one more.
    Raises Unmappable naming the prim when something cannot be reproduced."""
    import mitsuba as mi

    register_plugins(mi)
    problems = unmappable(scene)
    if problems:
        raise Unmappable("; ".join(problems))
    d: dict = {"type": "scene", "sensor": sensor(scene, width, height, spp),
               "integrator": integrator(max_depth)}
    mats = scene.materials
    for i, (mesh, (corners, normals, tangents)) in enumerate(zip(scene.meshes, mesh_arrays(scene))):
        mat = mats[mesh.material] if mesh.material >= 0 else None
        if mat is not None and mat.kind == MaterialKind.HAIR:
            raise Unmappable(f"{mesh.path}: hair material on a mesh")
        b, swap = bsdf(mat)
        emitter = None
        if mesh.light >= 0:
            light = scene.lights[mesh.light]
            if light.two_sided:
                raise Unmappable(f"{light.path}: two-sided mesh light")
            emitter = mi.load_dict(area(light.radiance))
        has_n = mesh.normals is not None
        d[f"mesh{i}"] = mitsuba_mesh(mi, mesh.path, corners, normals if has_n else None,
                                     tangent_uvs(corners, tangents, swap), mi.load_dict(b), emitter)
    for i, light in enumerate(scene.lights):
        if light.kind == LightKind.MESH:
            continue
        if light.kind == LightKind.DOME:
            d[f"light{i}"] = dome(mi, light)
            continue
        for j, s in enumerate(light_shapes(light)):
            d[f"light{i}_{j}"] = s
    if scene.curves:
        folder = tempfile.mkdtemp(prefix="warp_pbr_mitsuba_")
        for i, (kind, path, mat) in enumerate(curve_files(scene, folder)):
            if mat < 0 or mats[mat].kind != MaterialKind.HAIR:
                raise Unmappable(f"{scene.curves[i].path}: curves need a warp:hair material")
            d[f"curves{i}"] = {"type": kind, "filename": path, "bsdf": hair_bsdf(mats[mat])}
    return d


def integrator(max_depth: int) -> dict:
    """Mitsuba's max_depth counts the camera segment: 1 = emitters seen directly, 2 = direct
    lighting, i.e. ours + 1. Russian roulette from depth 5 (Mitsuba's default)."""
    return {"type": "path", "max_depth": int(max_depth) + 1, "hide_emitters": False}


CUDA_PASS_SPP = 16  # cuda_ad_rgb hit CUDA_ERROR_ILLEGAL_ADDRESS on hair at 64 spp in one pass (H200)


def render(mi_scene, spp: int, seed: int = 0, integrator_obj=None, pass_spp: int | None = None) -> np.ndarray:
    """(H, W, 3) float32, row 0 at the top (Mitsuba's film already is). On the CUDA variants the
    samples go in passes of at most CUDA_PASS_SPP (equal weights, distinct seeds), averaged."""
    import mitsuba as mi

    if pass_spp is None:
        pass_spp = CUDA_PASS_SPP if mi.variant().startswith("cuda") else spp
    acc, done, k = None, 0, 0
    while done < spp:
        n = min(pass_spp, spp - done)
        img = mi.render(mi_scene, spp=int(n), seed=int(seed) + 7919 * k, integrator=integrator_obj)
        img = np.asarray(img, np.float64)[..., :3] * n
        acc = img if acc is None else acc + img
        done, k = done + n, k + 1
    return (acc / spp).astype(np.float32)
