"""--method ltc-shadow against the reference PT with shadows (max_depth 1), against `ltc`, and
against its own shadow-ray mode.

Bounds, each stated where it is used:
- diffuse receivers: PT noise, as tests/test_ltc_shading.assert_within (5 sigma per pixel,
  3 sigma on the image mean), on floor pixels whose whole footprint sees the floor;
- GGX receivers: the iso table's measured error (TABLE_ISO_P90 / _P99 of test_ltc_shading);
- rays:N: RMS distance to the analytic image falls as 1/sqrt(N) (ratio 2 per 4x N, +-40%).
"""

import json

import numpy as np
import pytest

import usd_scenes
from closed_forms import pixel_floor_points
from conftest import add_preview_material
from test_ltc_shading import (
    LTC_SPP, PT_SPP, RES, TABLE_ISO_P90, TABLE_ISO_P99, assert_within, data_path, energy_errors, floor_only,
    glossy_scene, render,
)
from usd_scenes.render import RenderOptions, render_with_stats
from usd_scenes.scene import Mesh
from warp_ltc.camera import camera_data
from warp_ltc.visibility import FLAG_STRADDLE


def box_mesh(path, lo, hi, material=0):
    """An axis-aligned box, outward counter-clockwise triangles."""
    lo, hi = np.asarray(lo, np.float32), np.asarray(hi, np.float32)
    p = np.array([[(lo, hi)[i][0], (lo, hi)[j][1], (lo, hi)[k][2]] for i in (0, 1) for j in (0, 1) for k in (0, 1)])
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    tri = np.array([t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))], np.int32)
    return Mesh(path, p.astype(np.float32), tri, material=material)


def unblocked_floor(scene, boxes):
    """floor_only, minus pixels whose footprint rays pass through an occluder's box (dilated
    by one pixel, as the footprint grid is finite)."""
    mask = floor_only(scene)[..., 0].copy()
    cam = camera_data(scene.camera, *RES)
    o = np.array(cam.origin, np.float64)
    d = pixel_floor_points(cam, *RES) - o
    blocked = np.zeros(mask.shape, bool)
    for lo, hi in boxes:
        with np.errstate(divide="ignore", invalid="ignore"):
            t0, t1 = (np.asarray(lo) - o) / d, (np.asarray(hi) - o) / d
        near, far = np.minimum(t0, t1).max(-1), np.maximum(t0, t1).min(-1)
        blocked |= ((near <= far) & (far > 0) & (near < 1)).any(-1)
    b = np.pad(blocked, 1)
    blocked = b[1:-1, 1:-1] | b[:-2, 1:-1] | b[2:, 1:-1] | b[1:-1, :-2] | b[1:-1, 2:]
    return np.broadcast_to((mask & ~blocked)[..., None], mask.shape + (3,))


def several_occluders(usd_stage):
    """A floor, two boxes (one floating over the other's shadow), an L-shaped prism (non-convex:
    decomposed), a tilted open quad (two-sided), under a rect light and a sphere light."""
    from pxr import Gf, UsdGeom, UsdLux

    stage, path = usd_stage()
    floor_m = add_preview_material(stage, "/Looks/Floor", diffuseColor=(0.5, 0.5, 0.5), roughness=1.0,
                                   specularColor=(0.0, 0.0, 0.0), useSpecularWorkflow=1)

    def mesh(name, pts, tris):
        m = UsdGeom.Mesh.Define(stage, name)
        m.CreatePointsAttr([Gf.Vec3f(*map(float, p)) for p in pts])
        m.CreateFaceVertexCountsAttr([3] * len(tris))
        m.CreateFaceVertexIndicesAttr([int(i) for t in tris for i in t])
        m.CreateSubdivisionSchemeAttr("none")
        from pxr import UsdShade

        UsdShade.MaterialBindingAPI.Apply(m.GetPrim()).Bind(floor_m)

    mesh("/Floor", [(-6, 0, 6), (6, 0, 6), (6, 0, -6), (-6, 0, -6)], [(0, 1, 2), (0, 2, 3)])
    for name, lo, hi in (("/BoxA", (-1.2, 0, -0.4), (-0.6, 0.6, 0.2)), ("/BoxB", (-1.0, 1.1, -0.3), (-0.5, 1.3, 0.5))):
        b = box_mesh(name, lo, hi)
        mesh(name, b.points, b.triangles)
    # L prism: the L (0,0)-(0.8,0)-(0.8,0.3)-(0.3,0.3)-(0.3,0.8)-(0,0.8) in XZ, 0.5 high, at x=0.4.
    L = np.array([(0, 0), (0.8, 0), (0.8, 0.3), (0.3, 0.3), (0.3, 0.8), (0, 0.8)]) + (0.4, -0.6)
    pts = [(x, y, z) for y in (0.0, 0.5) for x, z in L]
    cap = [(3, 0, 1), (3, 1, 2), (3, 4, 5), (3, 5, 0)]  # fanned from the reflex corner (3)
    tris = [(a, c, b) for a, b, c in cap] + [(a + 6, b + 6, c + 6) for a, b, c in cap]
    for i in range(6):
        j = (i + 1) % 6
        tris += [(i, j, j + 6), (i, j + 6, i + 6)]
    mesh("/LPrism", pts, tris)
    mesh("/Quad", [(-0.2, 0.9, 0.6), (0.4, 1.1, 0.6), (0.4, 1.1, 1.0), (-0.2, 0.9, 1.0)], [(0, 1, 2), (0, 2, 3)])
    rect = UsdLux.RectLight.Define(stage, "/Rect")
    rect.CreateWidthAttr(1.2)
    rect.CreateHeightAttr(0.8)
    rect.CreateIntensityAttr(15.0)
    x = UsdGeom.Xformable(rect)
    x.AddTranslateOp().Set(Gf.Vec3d(0.0, 2.6, 0.0))
    x.AddRotateXYZOp().Set(Gf.Vec3f(-90.0, 0.0, 0.0))
    sph = UsdLux.SphereLight.Define(stage, "/Sphere")
    sph.CreateRadiusAttr(0.15)
    sph.CreateIntensityAttr(40.0)
    UsdGeom.Xformable(sph).AddTranslateOp().Set(Gf.Vec3d(1.5, 2.0, 1.0))
    cam = UsdGeom.Camera.Define(stage, "/Camera")
    cam.CreateFocalLengthAttr(22.0)
    cam.CreateClippingRangeAttr(Gf.Vec2f(0.05, 100))
    cx = UsdGeom.Xformable(cam)
    cx.AddTranslateOp().Set(Gf.Vec3d(0.0, 5.0, 4.0))
    cx.AddRotateXOp().Set(-50.0)
    stage.Save()
    scene = usd_scenes.load(path)
    boxes = [(m.points.min(0), m.points.max(0)) for m in scene.meshes if m.path != "/Floor"]
    return scene, boxes


# --- diffuse receivers --------------------------------------------------------------------------


def test_01_shadow_box_matches_pt():
    scene = usd_scenes.load(data_path("shadow_box.usda"))
    img, stats = render(scene, "ltc-shadow", LTC_SPP)
    ref, pstats = render(scene, "pt", PT_SPP)
    b = scene.meshes[1].points
    mask = unblocked_floor(scene, [(b.min(0), b.max(0))])
    assert mask.mean() > 0.4
    assert_within(img, ref, pstats["_variance_of_mean"], mask)
    unshadowed, _ = render(scene, "ltc", LTC_SPP)
    assert (unshadowed - img)[mask].max() > 0.05 * img.max()  # the test does see a shadow
    assert stats["fallback"] == 0 and stats["analytic"] > 0 and np.isfinite(img).all()


def test_02_several_occluders_match_pt(usd_stage):
    scene, boxes = several_occluders(usd_stage)
    img, stats = render(scene, "ltc-shadow", LTC_SPP)
    ref, pstats = render(scene, "pt", PT_SPP)
    mask = unblocked_floor(scene, boxes)
    assert mask.mean() > 0.3
    print({k: stats[k] for k in ("occluder_parts", "occluder_meshes", "pairs", "skipped_no_occluder", "analytic",
                                 "fallback", "parts_overlapping", "pieces")})
    assert stats["occluder_meshes"]["decomposed"] == 1  # the L prism
    assert stats["fallback"] <= 0.01 * stats["pairs"]
    assert_within(img, ref, pstats["_variance_of_mean"], mask)
    assert np.isfinite(img).all()


# --- GGX receivers ------------------------------------------------------------------------------


@pytest.mark.parametrize("alpha", [0.1, 0.3])
def test_03_ggx_shadowed_highlight_within_table_error(alpha):
    """test_ltc_shading's glossy floor, with a bar shadowing part of the highlight."""
    scene = glossy_scene(alpha, alpha, (1.0, 1.0, 1.0))
    scene.meshes.append(box_mesh("/bar", (-0.15, 0.3, -2.0), (0.1, 0.5, 0.5), material=0))
    img, stats = render_with_stats(scene, "ltc-shadow", RenderOptions(spp=LTC_SPP, device="cpu"))
    ref, _ = render_with_stats(scene, "pt", RenderOptions(spp=1024, max_depth=1, device="cpu"))
    unshadowed, _ = render_with_stats(scene, "ltc", RenderOptions(spp=LTC_SPP, device="cpu"))
    floor = np.ones(img.shape[:2], bool)  # the bar's own pixels are GGX too: keep them
    l1, worst = energy_errors(img[..., 0][floor].astype(np.float64), ref[..., 0][floor].astype(np.float64))
    assert np.abs(unshadowed - img).sum() > 0.05 * img.sum()  # the bar shadows the highlight
    assert l1 <= TABLE_ISO_P90, f"energy-weighted error {l1:.3f}"
    assert worst <= TABLE_ISO_P99, f"worst highlight pixel {worst:.3f}"


# --- robustness and reporting ------------------------------------------------------------------


def test_04_fallback_is_counted_and_finite():
    """A box through the light's plane straddles it: those pairs take the shadow-ray path."""
    scene = usd_scenes.load(data_path("shadow_box.usda"))
    scene.meshes.append(box_mesh("/post", (0.3, 2.5, -0.2), (0.5, 3.5, 0.2), material=0))
    img, stats = render(scene, "ltc-shadow", 1)
    counts = stats["_counts"]
    assert stats["fallback"] > 0 and stats["flags_or"] & FLAG_STRADDLE
    assert stats["fallback_pixels"] == np.count_nonzero(counts[..., 3])
    assert stats["shadow_rays"] > 0 and np.isfinite(img).all() and img.min() >= 0.0
    assert stats["analytic"] + stats["fallback"] + stats["skipped_no_occluder"] == stats["pairs"]


def test_04b_occluders_are_built_once_per_upload():
    """A second frame on the same DeviceScene reuses the occluders and LTC light data; the
    fallback's shadow rays still follow the frame's seed; the image is the same as a fresh build."""
    from usd_scenes.device import upload
    from warp_ltc.methods import render_ltc_shadow_method

    scene = usd_scenes.load(data_path("shadow_box.usda"))
    scene.meshes.append(box_mesh("/post", (0.3, 2.5, -0.2), (0.5, 3.5, 0.2), material=0))  # some fallback pairs
    ds = upload(scene, "cpu")
    opts = lambda seed: RenderOptions(spp=1, seed=seed, device="cpu", resolution=(24, 24), max_depth=1)  # noqa: E731
    a, _ = render_ltc_shadow_method(scene, ds, opts(0))
    keys = set(ds.derived)
    b, _ = render_ltc_shadow_method(scene, ds, opts(0))
    c, _ = render_ltc_shadow_method(scene, ds, opts(1))
    fresh, _ = render_ltc_shadow_method(scene, upload(scene, "cpu"), opts(1))
    assert {k[0] for k in keys} == {"ltc_light_data", "occluders"} and set(ds.derived) == keys
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(c, fresh)
    assert not np.array_equal(a, c)  # another seed, other fallback rays


def test_04c_max_loop_edges_trades_exactness_for_the_fallback():
    """default.usda's UV sphere has silhouettes of dozens of edges: exact by default, and with
    max_loop_edges = 12 those pairs take the shadow-ray fallback (counted, FLAG_LOOP), which
    agrees with the exact image to its noise. Bad values are refused by name."""
    from warp_ltc.shadow import parse_max_loop_edges
    from warp_ltc.visibility import FLAG_LOOP

    scene = usd_scenes.load(data_path("default.usda"))
    exact, se = render(scene, "ltc-shadow", 1)
    capped, sc = render(scene, "ltc-shadow", 1, max_loop_edges=12)
    print(f"fallback pairs: exact {se['fallback']}, capped {sc['fallback']} of {sc['pairs']}")
    assert sc["fallback"] > se["fallback"] + 20 and sc["flags_or"] & FLAG_LOOP and not se["flags_or"] & FLAG_LOOP
    assert np.isfinite(capped).all()
    assert abs(capped.mean() - exact.mean()) < 0.02 * exact.mean()
    assert parse_max_loop_edges("0") == 0 and parse_max_loop_edges(24) == 24
    for bad in (1, -4, "many"):
        with pytest.raises(ValueError, match="max-loop-edges"):
            parse_max_loop_edges(bad)


def test_05_rays_converge_to_analytic():
    """--visibility rays:N: the RMS distance to the analytic image halves per 4x N."""
    scene = usd_scenes.load(data_path("shadow_box.usda"))
    ana, _ = render(scene, "ltc-shadow", 1)
    err = []
    for n in (4, 16, 64, 256):
        img, st = render(scene, "ltc-shadow", 1, visibility=f"rays:{n}")
        assert st["visibility"] == f"rays:{n}" and np.isfinite(img).all()
        err.append(np.sqrt(np.mean((img - ana) ** 2)))
    ratios = np.array(err[:-1]) / np.array(err[1:])
    print(f"rms {np.round(err, 5)}, ratios {np.round(ratios, 2)}")
    assert np.all((ratios > 1.4) & (ratios < 2.8)), ratios
    slope = np.polyfit(np.log([4, 16, 64, 256]), np.log(err), 1)[0]
    assert -0.65 < slope < -0.35, slope


def test_06_unoccluded_scene_is_exactly_ltc():
    scene = usd_scenes.load(data_path("unoccluded.usda"))
    a, sa = render(scene, "ltc-shadow", 4)
    b, _ = render(scene, "ltc", 4)
    assert sa["skipped_no_occluder"] == sa["pairs"] > 0 and "visibility" in sa["skipped"]
    np.testing.assert_array_equal(a, b)


def test_07_no_cull_and_per_triangle_parts_agree():
    """Culling only skips work; per-triangle parts cast the same shadow as convex parts."""
    scene = usd_scenes.load(data_path("shadow_box.usda"))
    a, sa = render(scene, "ltc-shadow", 1)
    b, sb = render(scene, "ltc-shadow", 1, cull=False)
    c, sc = render(scene, "ltc-shadow", 1, decompose=False)
    assert sb["skipped_no_occluder"] == 0 and sb["parts_tested"] > sa["parts_tested"]
    assert sc["occluder_parts"] > sa["occluder_parts"]
    np.testing.assert_allclose(b, a, rtol=1e-4, atol=1e-5 * a.max())
    np.testing.assert_allclose(c, a, rtol=1e-4, atol=1e-5 * a.max())


def test_08_cli_visibility_flag_and_json(tmp_path, capsys):
    from usd_scenes.cli import main

    out = tmp_path / "x.exr"
    rc = main([data_path("shadow_box.usda"), "-o", str(out), "--method", "ltc-shadow", "--spp", "1", "--device",
               "cpu", "--resolution", "8", "8", "--json", "--no-preview", "--visibility", "rays:4", "--max-depth", "1"])
    report = json.loads(capsys.readouterr().out)
    assert rc == 0 and report["method"] == "ltc-shadow" and report["visibility"] == "rays:4"
    assert {"occluders", "compile", "shade_visibility"} <= set(report["stages"])
    assert main([data_path("shadow_box.usda"), "-o", str(out), "--method", "ltc-shadow", "--device", "cpu",
                 "--visibility", "rays:x"]) != 0


def test_09_mesh_light_shadowed_by_a_box():
    """A convex mesh light (silhouette as the light polygon), never shadowed by itself."""
    scene = usd_scenes.load(data_path("mesh_light.usda"))
    scene.meshes.append(box_mesh("/occ", (-0.3, 0.2, -0.3), (0.2, 0.4, 0.2), material=0))
    img, stats = render(scene, "ltc-shadow", LTC_SPP // 4)
    ref, pstats = render(scene, "pt", PT_SPP)
    mask = unblocked_floor(scene, [(m.points.min(0), m.points.max(0)) for m in scene.meshes[1:]])
    assert stats["occluder_sets"] == 2 and stats["fallback"] == 0 and stats["analytic"] > 0
    assert_within(img, ref, pstats["_variance_of_mean"], mask)
